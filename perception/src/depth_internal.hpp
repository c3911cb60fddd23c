// Internals shared by the depth methods (not installed; perception/src only).
#pragma once

#include <chrono>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "armeye/core/camera.hpp"
#include "armeye/core/scan.hpp"
#include "armeye/perception/depth.hpp"

namespace armeye::depth_internal {

/// A scan reduced to what matching needs: undistorted 8-bit gray images on one pinhole camera and
/// every frame's pose relative to the reference camera.
struct PreparedScan {
  PinholeCamera camera;                        ///< undistorted
  std::vector<cv::Mat> gray;                   ///< CV_8U per frame, camera size
  std::vector<Eigen::Isometry3d> T_ref_frame;  ///< frame camera -> reference camera
  std::vector<double> baseline_m;              ///< camera-centre distance to the reference
  int reference = 0;
};

/// Validates the scan (throws std::invalid_argument naming the problem) and prepares it.
PreparedScan Prepare(const Scan& scan);

/// Estimates [min, max] depth of the reference view by tracking corners (pyramidal Lucas-Kanade
/// with a forward-backward check) into a ladder of views of growing baseline (each <= 4x the
/// previous), every one after the nearest started from the position the depth so far predicts,
/// and triangulating them (eqs. 2.2-2.5); robust 4th/96th percentiles. False when too few points
/// triangulate. Large motions on repetitive textures are never searched for, only predicted.
bool EstimateDepthRange(const PreparedScan& prepared, double* min_depth_m, double* max_depth_m);

/// Other frames chosen for matching: farthest-point sampling of camera centres with the
/// reference counted as already chosen, at most max_views (0 = all), widest baseline first.
std::vector<int> SelectViews(const PreparedScan& prepared, int max_views);

/// Largest image displacement (px, full resolution) that a point at inverse depth rho_max can
/// have between the reference and frame j, over the image's corners and centre, relative to the
/// displacement at rho_min: the disparity span a sweep over [rho_min, rho_max] must cover.
double DisparitySpanPx(const PreparedScan& prepared, int j, double rho_min, double rho_max);

/// Collects stage timings.
class StageTimer {
 public:
  explicit StageTimer(std::vector<DepthStageTiming>* out) : out_(out) {}
  void Mark(const std::string& stage) {
    const auto now = std::chrono::steady_clock::now();
    out_->push_back({stage, std::chrono::duration<double>(now - last_).count()});
    last_ = now;
  }
  /// Starts the next stage now (time since the last mark is not counted).
  void Restart() { last_ = std::chrono::steady_clock::now(); }

 private:
  std::vector<DepthStageTiming>* out_;
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

/// The methods. Both fill depth_m, confidence, min/max_depth_m and timings (not points_base,
/// valid_fraction, total_seconds, camera: ReconstructDepth does those).
void ReconstructFast(const PreparedScan& prepared, const DepthOptions& options, DepthResult* out);
void ReconstructThesis(const PreparedScan& prepared, const DepthOptions& options, DepthResult* out);

/// Resolves the search range: the options' when given, otherwise estimated and widened by
/// options.range_margin_near/far, otherwise a broad default [0.2, 20] m.
void ResolveDepthRange(const PreparedScan& prepared, const DepthOptions& options,
                       double* min_depth_m, double* max_depth_m);

}  // namespace armeye::depth_internal
