// The four steps of door handle localization (thesis 2.3), each usable and testable on its own.
// armeye/perception/handle.hpp chains them into FindHandle; most callers want that instead.
//
//   1. FitDoorLine: RANSAC line on the x-y projection of the base-frame cloud (eqs. 2.7-2.8,
//      iterations from eq. A.1), refined as the smallest eigenvector of the inliers' covariance
//      (eqs. 2.9-2.10). The door plane is the vertical plane through that line.
//   2. MeanShift1D: Gaussian-kernel mean shift on the points' offsets along the door normal
//      (eq. 2.11, appendix B): seeds evenly spaced through the sorted values, every value between
//      a seed and its mode joins that mode, the rest are shifted individually.
//   3. LabelClusterComponents: 8-connected components of pixels of equal cluster id.
//   4. FitHandleBox: the box of eqs. 2.12-2.15 around the handle points.
// Plus the beyond-thesis RejectSpecks (3-D connectivity inside the handle component).
//
// All functions are pure, deterministic for a given seed, and safe to call concurrently.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "armeye/core/cloud.hpp"
#include "armeye/core/scan.hpp"

namespace armeye {

// ---------------------------------------------------------------------------------------------
// Step 1: the door line.

/// RANSAC parameters of the door line fit (thesis 2.3, appendix A).
struct DoorLineOptions {
  double inlier_threshold_m = 0.01;   ///< t of eq. 2.7 (thesis: 1 cm)
  double success_probability = 0.99;  ///< z of eq. A.1: chance that one sample is outlier-free
  /// w of eq. A.1 assumed before any sample is scored; the iteration count k = ln(1-z)/ln(1-w^2)
  /// is then lowered as better inlier ratios are observed (adaptive RANSAC).
  double assumed_inlier_ratio = 0.2;
  int max_iterations = 2000;  ///< hard cap on k
  /// Beyond the thesis: score a sample by the truncated quadratic sum_i min(r_i^2, t^2) (MSAC)
  /// instead of the inlier count of eq. 2.7, so a line tilted to catch a door frame 2 cm in
  /// front does not beat the door. The iteration count still follows the inlier ratio.
  bool truncated_quadratic_score = true;
  /// The truncation s of that score, min(r_i^2, s^2) (0 = t). Tighter than t: at s = t a line
  /// tilted 7 degrees through a door and a frame 2 cm proud of it scores as well as the door
  /// (the door suite's partial-lever-lock-wood from exact depth); at s = t / 2 the door wins
  /// (test FitDoorLine.KeepsTheDoorWhenATiltedLineAlsoCatchesAFrameTwoCentimetresProud). Inlier
  /// counts (eq. A.1's w) and the refinement still use t.
  double score_threshold_m = 0.005;
  /// The truncation s in effect: score_threshold_m, or t when it is 0.
  double ScoreThresholdM() const {
    return score_threshold_m > 0.0 ? score_threshold_m : inlier_threshold_m;
  }
  /// At least this many samples whatever eq. A.1 says (it says 6 for w = 0.8, too few to sample
  /// two door points when a frame competes), and samples are scored on at most score_points
  /// evenly strided points (0 = all); the refinement uses all points.
  int min_iterations = 50;
  int score_points = 20000;
  /// Least-squares refinements (eqs. 2.9-2.10) on the inliers, repeated until the inliers stop
  /// changing (the fit's fixed point), at most refine_iterations times. The thesis does one, on
  /// the inliers within t. On reconstructed untextured paint (6 mm noise) each refinement moves
  /// a line that started a few degrees off by only part of the way: three left the door suite's
  /// paint-lever 2.4 degrees off, the fixed point is 0.9 degrees off.
  int refine_iterations = 20;
  /// Beyond the thesis: from the second refinement on, the inliers are re-selected within
  /// refine_sigmas robust standard deviations (1.4826 MAD) of the previous fit's residuals,
  /// clamped to [t / 10, t], so that a handle rose 1 cm out does not tilt the door. 0 keeps t.
  double refine_sigmas = 3.0;
  /// Beyond the thesis: the camera faces the door, so when FitDoorLine is given a viewing
  /// direction, samples whose normal is more than this far from it (degrees, either sign) are
  /// not scored: the side face of a protruding wall or frame, seen obliquely, cannot be the door.
  /// >= 90 disables the prior.
  double max_view_angle_deg = 30.0;
  std::uint64_t seed = 0x5eed;  ///< random sampling is deterministic for a given seed

  bool IsValid(std::string* error) const;
};

/// The door's trace in the horizontal x-y plane of the base frame.
struct DoorLine {
  Eigen::Vector2d point_m = Eigen::Vector2d::Zero();  ///< p_l: the inliers' centroid (eq. 2.10)
  Eigen::Vector2d normal = Eigen::Vector2d::UnitX();  ///< unit; sign arbitrary (caller orients it)
  int n_inliers = 0;   ///< within inlier_threshold_m of the refined line
  int iterations = 0;  ///< RANSAC samples drawn
  /// Robust standard deviation (1.4826 MAD) of the last refinement's inlier residuals: the
  /// door's depth noise.
  double residual_sigma_m = 0.0;
};

/// Eq. A.1: iterations so that with probability z at least one sample of `sample_size` points
/// has no outlier when a fraction w of the data are inliers. Returns a value >= 1; huge counts
/// are clamped to INT32_MAX.
int RansacIterations(double success_probability, double inlier_ratio, int sample_size);

/// Fits the door line to points in the x-y plane (metres). Returns false (line untouched) when
/// there are fewer than 2 distinct points or no sample gives a line with 2 inliers.
/// `view_direction_xy`: the horizontal direction the camera looks in (any length; zero = unknown,
/// no prior); with it, lines more than options.max_view_angle_deg from facing the camera are
/// not considered. Throws std::invalid_argument when options are invalid.
bool FitDoorLine(const std::vector<Eigen::Vector2f>& points_xy_m, const DoorLineOptions& options,
                 DoorLine* line,
                 const Eigen::Vector2d& view_direction_xy = Eigen::Vector2d::Zero());

/// Points within `threshold_m` of the line (eq. 2.7's inliers).
int CountDoorLineInliers(const std::vector<Eigen::Vector2f>& points_xy_m, const DoorLine& line,
                         double threshold_m);

/// Beyond the thesis: the door line refined against the scan's images. Reconstructed depth of
/// an untextured door is a noisy, slanted guess, and its few confident points are the handle's
/// textured rose (a centimetre proud) and shadow edges (door suite paint-lever-lock: step 1 fits
/// 3.0 degrees off). The images hold the door exactly at its edges (shadow boundaries, grain,
/// paint marks): each such pixel of the reference view is swept alone along its ray through
/// planes parallel to step 1's, to where the other views agree best, and the door line is fitted
/// again to those points, which are a fraction of a millimetre deep.
struct DoorViewOptions {
  bool enabled = true;
  /// Reference pixels take part where the grey-level gradient (central differences, grey levels
  /// per pixel) is at least min_gradient, their point lies within band_m of step 1's line, and no
  /// structure standing 1.5 band_m or more out of the door (a handle, a frame) is within
  /// contour_px pixels (beside its silhouette the door is hidden or uncovered in other views).
  double min_gradient = 3.0;
  double band_m = 0.01;
  int contour_px = 24;
  int max_pixels = 300;  ///< evenly strided subset of the qualifying pixels
  int min_pixels = 100;  ///< fewer pixels, or points, or fewer than half as many inliers: no change
  int max_views = 6;     ///< the other views compared, evenly spread over the scan
  /// The sweep: offsets within +-search_offset_m of step 1's plane in sweep_step_m steps, the
  /// minimum refined by a parabola; kept when every offset more than 3 steps away costs at least
  /// 1 / distinct_ratio times more.
  double search_offset_m = 0.015;
  double sweep_step_m = 0.001;
  double distinct_ratio = 0.7;
  /// Residuals (grey levels) are truncated here, so views where the pixel is hidden cost a
  /// constant.
  double residual_cap = 10.0;
  /// The line fit to the swept points: FitDoorLine with this inlier threshold, its normal within
  /// search_angle_deg of step 1's, at least min_inlier_fraction of the points inliers.
  double point_threshold_m = 0.002;
  double search_angle_deg = 5.0;
  double min_inlier_fraction = 0.3;
  /// The refined line replaces step 1's only when its points spread less about it than the
  /// cloud's about step 1's line (DoorLine::residual_sigma_m): on the door suite exact depth
  /// spreads 0.04 mm, the swept points 0.5-0.9 mm, reconstructed depth 1.7-5.4 mm.
  bool keep_more_precise_cloud = true;

  bool IsValid(std::string* error) const;
};

/// What RefineDoorLineInViews did.
struct DoorViewRefinement {
  bool refined = false;  ///< false: step 1's line kept (too little evidence, a more precise
                         ///< cloud, or turned off); the other figures are still filled in
  int n_pixels = 0;      ///< reference pixels swept
  int n_views = 0;       ///< other views compared
  int n_points = 0;      ///< pixels with a distinct depth
  int n_inliers = 0;     ///< of those, on the refined line
  double residual_sigma_m = 0.0;  ///< their robust spread about it
  double angle_change_deg = 0.0;  ///< refined normal minus step 1's, about the vertical
  double offset_change_m = 0.0;   ///< along the normal, at the pixels' centroid
};

/// Refines the vertical door plane through `line` (base frame x-y) from the reference view's
/// edge pixels near it, each placed in depth by the agreement of the other views of `scan`:
/// cost(o) = mean_j min((I_j(pi_j(X(o))) - I_ref(u))^2, cap^2) with X(o) the pixel's ray at offset
/// o from the plane. `points_base_m` is the reference view's organized cloud (CV_32FC3; its points
/// give the rays; any resolution: they are projected with scan.camera, distortion included).
/// Frames whose image is empty or of another size are skipped. The normal keeps its sign;
/// n_inliers is left to the caller (CountDoorLineInliers). Throws std::invalid_argument for invalid
/// options.
DoorViewRefinement RefineDoorLineInViews(const cv::Mat& points_base_m, const Scan& scan,
                                         const DoorViewOptions& options, DoorLine* line);

// ---------------------------------------------------------------------------------------------
// Step 2: 1-D mean shift.

/// Mean shift of eq. 2.11. The kernel is the thesis' Gaussian exp(-(y - x)^2 / h^2) (the printed
/// exponent lacks its minus sign), truncated at
/// `support_bandwidths` * h (at 4 h a point's weight is e^-16 = 1e-7 of the centre's). Values are
/// binned at `bin_bandwidths` * h and the kernel sums are convolved once onto that grid, so a
/// mean shift step costs O(1) whatever the number of points; with the default h/20 bins the
/// modes agree with the exact (unbinned, untruncated) iteration to within 0.01 mm at h = 1 cm
/// (unit test MeanShift1D.FindsThreeKnownModesAndLabelsTheirPoints).
struct MeanShiftOptions {
  double bandwidth_m = 0.01;  ///< h (thesis: 1 cm)
  int n_seeds = 1000;         ///< evenly spaced starting points (thesis: 1000)
  double support_bandwidths = 4.0;
  double bin_bandwidths = 0.05;
  double convergence_m = 1e-7;  ///< stop when a step is shorter than this
  int max_iterations = 1000;    ///< per trajectory
  /// Trajectories ending closer than merge_bandwidths * h share a mode (the thesis' "converge to
  /// a cluster center close to each other").
  double merge_bandwidths = 0.1;
  int max_bins = 1 << 21;  ///< the bin grows when the value range would need more bins

  bool IsValid(std::string* error) const;
};

struct MeanShiftResult {
  std::vector<double> modes_m;       ///< cluster centres, ascending
  std::vector<int> counts;           ///< values per mode
  std::vector<double> mode_density;  ///< kernel sum (in points) at each mode
  /// valley_density[i]: lowest kernel sum between modes i and i + 1 (size = modes - 1).
  std::vector<double> valley_density;
  std::vector<int> labels;  ///< per input value: index into modes_m
  int n_seeds = 0;          ///< trajectories started from seeds
  int n_seed_assigned = 0;  ///< values assigned by lying between a seed and its mode
  int n_individual = 0;     ///< values shifted individually
  double bin_m = 0.0;       ///< histogram bin actually used

  /// Lowest kernel sum between modes a and b (indices, any order); the mode's own when a == b.
  double LowestDensityBetween(int a, int b) const;
};

/// Clusters 1-D values (metres, all finite). Empty input gives an empty result.
/// Throws std::invalid_argument when options are invalid or a value is not finite.
MeanShiftResult MeanShift1D(const std::vector<float>& values_m, const MeanShiftOptions& options);

/// The same, reusing *result's storage (no allocation in steady state for a loop).
void MeanShift1D(const std::vector<float>& values_m, const MeanShiftOptions& options,
                 MeanShiftResult* result);

// ---------------------------------------------------------------------------------------------
// Step 3: connected components.

struct ComponentStats {
  int cluster = -1;  ///< the cluster id all its pixels share
  int n_pixels = 0;
  int min_row = 0, max_row = 0, min_col = 0, max_col = 0;  ///< bounding rectangle, inclusive
};

/// 8-connected components of `cluster_ids` (CV_32S; pixels < 0 belong to no cluster), two
/// pixels joining when their ids are equal. Writes component ids (CV_32S, -1 where the cluster
/// id is < 0, else 0..n-1 in raster order of first pixel; reuses *component_ids' memory when it
/// has the right size and type) and per-component stats; returns n.
int LabelClusterComponents(const cv::Mat& cluster_ids, cv::Mat* component_ids,
                           std::vector<ComponentStats>* stats);

// ---------------------------------------------------------------------------------------------
// Step 4: the box.

/// The handle box of eqs. 2.12-2.15: the points are expressed in the door frame D (first axis
/// up x n, second axis up), the long axis is the largest principal component of their 2-D
/// projection, the box's top face is parallel to the door and the box encloses every point,
/// from the door plane (n . p = door_offset_m) out to the farthest point (and behind the plane
/// as far as any point lies behind it).
/// `door_normal_base` must be horizontal and unit (throws std::invalid_argument otherwise); it
/// becomes the third axis. Axes rows: long, second, normal; right-handed. Empty input gives a
/// zero box at the origin.
/// `round_ratio` (beyond the thesis, the ground truth's convention): when the smaller principal
/// value is at least round_ratio times the larger (a round knob), the long axis is the horizontal
/// door direction up x n instead of an arbitrary principal direction; >= 1 never.
/// `front_trim_fraction` (beyond the thesis): the front face (the extent along the door normal,
/// away from the door) sits at the (1 - front_trim_fraction) quantile of the points' offsets
/// instead of their maximum, so a few depth outliers in front of the handle do not push it out;
/// the handle's front is a surface, so its points crowd there and a small trim moves it by a
/// fraction of a millimetre. The in-plane extents still enclose every point (a thin lever keeps
/// its tip; specks are RejectSpecks' job). 0 = the thesis; must be in [0, 0.5).
OrientedBox FitHandleBox(const std::vector<Eigen::Vector3f>& handle_points_base_m,
                         const Eigen::Vector3d& door_normal_base, double door_offset_m,
                         double round_ratio = 0.9, double front_trim_fraction = 0.0);

// ---------------------------------------------------------------------------------------------
// Beyond the thesis: specks.

/// Outlier specks that the image neighbourhood glues to the handle (thesis figure 2.10(a),(e)).
struct SpeckOptions {
  bool enabled = true;
  /// Two 8-neighbouring handle pixels stay connected when their points are at most this far
  /// apart in 3-D; depth outliers sit behind such a jump.
  double max_jump_m = 0.005;
  /// Pieces with fewer points than this fraction of the largest piece are specks. Connectivity,
  /// not shape, decides, so a lever one pixel wide survives.
  double min_piece_fraction = 0.1;

  bool IsValid(std::string* error) const;
};

/// Splits the non-zero pixels of `mask` (CV_8U, size of `points_base_m`) into pieces connected
/// in 3-D and returns the mask (CV_8U, 0/255) of the pieces kept; *n_removed counts the rest.
/// Pixels whose point is not finite are dropped. Returns `mask` unchanged (as 0/255) when disabled.
cv::Mat RejectSpecks(const cv::Mat& points_base_m, const cv::Mat& mask, const SpeckOptions& options,
                     int* n_removed);

/// The same, writing into *kept (CV_8U, reused when it has the right size; must not share data
/// with `mask`).
void RejectSpecks(const cv::Mat& points_base_m, const cv::Mat& mask, const SpeckOptions& options,
                  cv::Mat* kept, int* n_removed);

}  // namespace armeye
