// Depth-map accuracy against ground truth: the measures `armeye eval depth` prints, reusable by
// any caller (pure computation, thread safe).
//
// Input: an estimated and a ground-truth depth map of the same view (CV_32F metres, NaN or <= 0
// = unknown), optionally the camera (for plane fits) and, for rectified two-view scans, the
// product fx * baseline that turns depth into disparity (d = fx b / z). Output: DepthMetrics.
#pragma once

#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "armeye/core/camera.hpp"
#include "armeye/core/scan.hpp"

namespace armeye {

/// One planar region of the ground truth and how flat the estimate is there (thesis table D.1).
struct PlanarRegionStats {
  int pixels = 0;             ///< region size (ground-truth inliers of the plane)
  int estimated_pixels = 0;   ///< of which the estimate has a depth
  double mean_depth_m = 0.0;  ///< ground-truth mean depth of the region
  double std_m = 0.0;  ///< RMS distance of the estimated points from the plane fitted to them
  double rms_to_gt_plane_m = 0.0;  ///< RMS distance of the estimated points from the true plane
  /// The same spread over the region's interior only: estimated pixels at least
  /// DepthEvalOptions::plane_interior_margin_px from any pixel outside the region (object
  /// outlines, other surfaces), so that it measures the surface's noise and std_m the noise plus
  /// how well the outlines of what stands on it are placed.
  int interior_pixels = 0;
  double interior_std_m = 0.0;
};

struct DepthMetrics {
  int gt_pixels = 0;                    ///< pixels with a ground-truth depth
  int matched_pixels = 0;               ///< of which the estimate has a depth too
  double completeness = 0.0;            ///< matched / gt
  double abs_rel = 0.0;                 ///< mean |z - z_gt| / z_gt over matched pixels
  double rmse_m = 0.0;                  ///< sqrt(mean (z - z_gt)^2) over matched pixels
  double delta_1_25 = 0.0;              ///< share of matched pixels with max(z/z_gt, z_gt/z) < 1.25
  std::optional<double> bad_disparity;  ///< two-view rectified: share of gt pixels with
                                        ///< |d - d_gt| > threshold, missing counted as bad
  std::vector<PlanarRegionStats> planes;  ///< largest planar regions of the ground truth
};

struct DepthEvalOptions {
  /// fx * baseline (px m) of a rectified pair; > 0 enables bad_disparity.
  double fx_baseline_px_m = 0.0;
  double bad_threshold_px = 1.0;
  /// Planar regions: at most this many, each covering >= min_plane_fraction of the gt pixels.
  int max_planes = 3;
  double min_plane_fraction = 0.05;
  /// A gt point belongs to a plane when within max(plane_tolerance_m, plane_tolerance_rel * z).
  double plane_tolerance_m = 0.002;
  double plane_tolerance_rel = 0.004;
  /// Width of the band along a region's outline left out of PlanarRegionStats::interior_std_m.
  int plane_interior_margin_px = 5;
  bool IsValid(std::string* error) const;
};

/// Compares `depth_m` with `gt_depth_m` (same size, else std::invalid_argument). Planar regions
/// need `camera` (the view's; unused when its width is 0): found by RANSAC on the ground-truth
/// points (deterministic seed), largest first.
DepthMetrics EvaluateDepth(const cv::Mat& depth_m, const cv::Mat& gt_depth_m,
                           const PinholeCamera& camera, const DepthEvalOptions& options = {});

/// fx * baseline when the scan is a rectified two-view pair (two frames, same rotation within
/// 1e-6, baseline along the camera x axis within 1e-6 relative, no distortion); nullopt otherwise.
std::optional<double> RectifiedFxBaseline(const Scan& scan);

}  // namespace armeye
