// Depth of the reference view from posed images (thesis 2.2 and appendix D).
//
// Input: a Scan (>= 2 frames of one camera, each with its camera-to-base pose T_base_camera, one
// of them the reference). Output: the reference view's depth in metres (z in the camera frame,
// NaN = no estimate), a confidence per pixel in [0, 1], the organized cloud in the base frame
// (eq. 2.6), and how long each stage took. Two methods sit behind this one call:
//
// - kFast (the default): multi-view plane sweep over inverse depth using the known poses. The
//   depth range comes from sparse tracked features (or the options), census matching costs of every
//   other view are fused per depth hypothesis by the mean of the best k views (occlusions), the
//   fused cost volume is aggregated semi-globally along 8 paths, the winner is refined to sub-plane
//   precision by a parabola, then coarse-to-fine refined on the finer pyramid levels, depth edges
//   re-decided at full resolution (against the nearer surface spreading over the farther one) and
//   the result refined to sub-pixel there; a two-view scan gets a left-right consistency check.
//   Confidence comes from the uniqueness and curvature of the cost curve; small holes are filled
//   from the background side, and untextured regions from the plane their edges agree on.
// - kThesis: the thesis' recipe, kept faithful as the reference the default is measured against:
//   TV-L1 optical flow (Zach et al. 2007, OpenCV DualTVL1) from the reference to every other frame,
//   every pixel triangulated at the closest approach of its two rays (eqs. 2.2-2.5, near-parallel
//   rays rejected), the depths fused by a median over a 5x5xN window.
//
// Pure computation: no file or device I/O. Lens distortion is removed first (core camera), so the
// depth map is of the distorted reference image's pixel grid only when the scan has no distortion;
// with distortion the depth is on the undistorted grid of the same K
// (PinholeCamera::Undistorted()), and points_base uses that camera.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "armeye/core/scan.hpp"

namespace armeye {

enum class DepthMethod { kFast, kThesis };

/// "fast" or "thesis".
std::string ToString(DepthMethod method);
/// Parses "fast" / "thesis"; false for anything else.
bool ParseDepthMethod(const std::string& text, DepthMethod* method);

/// Parameters of ReconstructDepth. Defaults are what the CLI uses; validate with IsValid.
struct DepthOptions {
  DepthMethod method = DepthMethod::kFast;

  /// Depth search range (metres along the reference's optical axis). Both 0 = estimated from the
  /// scan by triangulating tracked features (widened by range_margin); otherwise 0 < min < max.
  double min_depth_m = 0.0;
  double max_depth_m = 0.0;
  /// Factors by which an estimated range is widened (min / near, max * far), >= 1. The near side
  /// gets more: untextured near surfaces (doors, walls) give no features to track.
  double range_margin_near = 2.0;
  double range_margin_far = 1.5;

  // --- kFast ---
  /// Largest number of depth planes swept on the coarsest level. The sweep starts on the finest
  /// pyramid level whose pixels x planes x views fits max_sweep_evaluations (with one plane step
  /// moving the widest-baseline view by about one pixel there), then refines level by level.
  int max_planes = 256;
  double max_sweep_evaluations = 64e6;
  /// Most pyramid levels below full resolution the sweep may start on (0 = full resolution only).
  int max_pyramid_levels = 3;
  /// Number of other views used (evenly spread over the baseline range, always including the
  /// widest on each side); 0 = all.
  int max_views = 6;
  /// The fused cost is the mean of the best ceil(best_view_fraction * views) view costs (>= 1).
  double best_view_fraction = 0.5;
  /// Semi-global penalties, in census-Hamming units per pixel step (small / large jumps).
  double sgm_p1 = 8.0;
  double sgm_p2 = 64.0;
  /// Pixels whose confidence is below this are dropped (0 keeps every estimate).
  double min_confidence = 0.1;
  /// Holes up to this many pixels (connected) are filled from their background side; 0 = off.
  int max_hole_area_px = 400;
  /// Two-view scans: largest left-right disagreement, in plane steps, that is still consistent.
  double lr_max_diff_planes = 1.5;
  /// Untextured regions (full-resolution 7x7 contrast below one grey level, >= 0.5 % of the
  /// image) take the plane in inverse depth that their textured edges agree on (RANSAC, at least
  /// half the edge band within 2 % of it), with confidence 0.2; regions whose edges disagree keep
  /// their estimate. Images whose flat surfaces carry visible sensor noise have no such region.
  bool fill_flat_planes = true;
  /// Depth the views cannot resolve is no estimate: a pixel is kept only when changing its depth
  /// by this fraction moves its image by at least half a pixel in at least one matched view.
  /// Near the epipole of a forward motion (the HoloLens scans) or far away on a short baseline the
  /// matching cost is flat in depth and the estimate is whatever smoothing carried there. 0 = off.
  double depth_resolution_fraction = 0.1;

  // --- kThesis ---
  /// TV-L1 pyramid levels (OpenCV nscales); 0 = enough for the largest expected motion.
  int tvl1_scales = 0;
  /// Half size of the median window (2 -> the thesis' 5x5xN).
  int median_radius_px = 2;
  /// Rays closer to parallel than this are not triangulated (eq. 2.5 degenerates).
  double min_ray_angle_deg = 0.05;

  /// False with a sentence in *error (may be null) for out-of-range values.
  bool IsValid(std::string* error) const;
};

/// Wall time of one stage of the reconstruction.
struct DepthStageTiming {
  std::string stage;  ///< e.g. "prepare", "range", "sweep", "sgm", "refine", "filter", "points"
  double seconds = 0.0;
};

/// Reference-view depth with its confidence and cloud.
struct DepthResult {
  DepthMethod method = DepthMethod::kFast;
  cv::Mat depth_m;       ///< CV_32F, reference view size, metres (z), NaN = no estimate
  cv::Mat confidence;    ///< CV_32F 0..1, 0 where depth_m is NaN
  cv::Mat points_base;   ///< CV_32FC3 organized, base frame, metres, NaN where unknown (eq. 2.6)
  PinholeCamera camera;  ///< the camera depth_m is on (undistorted when the scan had distortion)
  double min_depth_m = 0.0;  ///< the searched range
  double max_depth_m = 0.0;
  std::vector<DepthStageTiming> timings;
  double total_seconds = 0.0;
  double valid_fraction = 0.0;  ///< share of pixels with a finite depth
};

/// Reconstructs the reference view's depth. Throws std::invalid_argument with one sentence for
/// invalid options or degenerate input: fewer than two frames, an invalid scan (image sizes
/// differing from the camera, bad reference), or no frame whose camera centre is at least 1 mm
/// from the reference's (identical poses give no parallax). Thread safety: reentrant; it uses
/// cv::parallel_for_ internally and does not change OpenCV's global thread count.
DepthResult ReconstructDepth(const Scan& scan, const DepthOptions& options = {});

}  // namespace armeye
