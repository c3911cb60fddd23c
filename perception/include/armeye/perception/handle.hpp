// Door handle localization of unknown shape (thesis chapter 2.3).
//
// The method needs no model of the handle: it finds the door and every structure around the
// handle and removes them. The door is the dominant vertical plane (RANSAC on the x-y projection),
// every point is clustered by its offset along the door normal (1-D mean shift), clusters are split
// into 8-connected image components, components touching both the top and the bottom of the image
// (door, frame, walls) are removed, and the largest remaining one is the handle, which gets the box
// of eqs. 2.12-2.15.
//
// Input: an organized cloud in the base frame (CV_32FC3, metres, z up, NaN where depth is
// unknown; DepthToPointsBase gives it from a depth map) and the camera centre in the base frame.
// Output: HandleResult: a status, the box (axes rows = long, second, door normal toward the
// camera), the door normal, the handle pixel mask, and how sure the result is.
//
// Beyond the thesis, each switchable in HandleOptions: only clusters in front of the door can be
// the handle; the top/bottom test uses the first and last image rows that hold points, with a
// small margin, so an invalid border band of the depth map does not hide the door; candidate
// components touching the handle in the image are merged into it (a lever's bar and its rose fall
// in different clusters); the handle grows into the pixels around it that stand out of the door
// plane (a rose within h of the door joins the door's cluster); outlier specks are cut off where
// they join the handle across a 3-D jump; the door line is refined robustly.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "armeye/core/cloud.hpp"
#include "armeye/perception/handle_steps.hpp"

namespace armeye {

/// Every parameter of the handle finder; the defaults are the thesis' where it gives one.
struct HandleOptions {
  DoorLineOptions door;
  /// Beyond the thesis: the door line refined against the scan's images when Find is given the
  /// scan (DoorViewOptions; the thesis options turn it off).
  DoorViewOptions door_views;
  MeanShiftOptions mean_shift;
  SpeckOptions specks;

  /// Fewer finite points than this: status kEmptyInput.
  int min_points = 100;
  /// The door line must hold at least this fraction of the finite points: else kNoDoor.
  double min_door_inlier_fraction = 0.1;
  /// Clusters (and handle components) with fewer points than this do not count: noise.
  int min_handle_points = 50;
  /// A component "touches" the top (bottom) edge when it reaches within this fraction of the
  /// image height of the first (last) image row that holds any point. 0 with a cloud valid to
  /// its border is the thesis' exact test.
  double edge_margin_fraction = 0.01;
  /// Only clusters whose mode lies at least this far in front of the door cluster's mode may be
  /// the handle (the handle sticks out toward the camera). Negative disables the test.
  double min_handle_offset_m = 0.005;
  /// Merge into the handle the candidate components (in front of the door, not through) that
  /// touch it in the image: a lever's rose and bar fall in different clusters. Specks that come
  /// along are cut off by `specks`.
  bool merge_adjacent_components = true;
  /// Grow the handle into neighbouring pixels of the door cluster that stand out of the door
  /// plane by at least max(grow_min_offset_m, grow_sigmas * the door's depth noise), within
  /// grow_max_distance_m (in the door plane) of the handle found so far: the rose or base of a
  /// handle, which mean shift lumps with the door when it is within about h of it. Pixels of
  /// other structures (walls, frames) are never taken.
  bool grow_into_door = true;
  double grow_min_offset_m = 0.003;
  double grow_sigmas = 4.0;
  double grow_max_distance_m = 0.03;
  /// Also grow into the offset band below that threshold where the door-cluster points near the
  /// handle at +o outnumber those at -o (the door's noise is symmetric about the door, a rose is
  /// not) by more than grow_excess_fraction of the points at +o.
  bool grow_excess_band = true;
  double grow_excess_fraction = 0.3;
  /// Beyond the thesis: the door is the farthest structure facing the camera (the handle, a
  /// frame or a protruding wall stand in front of it). When at least this fraction of the finite
  /// points lies more than 2 t behind the fitted door line, the line is fitted again to those
  /// points, up to door_behind_max_steps times; the farther line is kept when it holds at least
  /// this fraction of the points. 0 = the first line (the thesis). The door line is also given
  /// the viewing direction (camera to the median point), see DoorLineOptions::max_view_angle_deg.
  double door_behind_min_fraction = 0.2;
  int door_behind_max_steps = 3;
  /// When Find is given a per-pixel depth confidence: only points at least this confident fit the
  /// door line (step 1; every point is still clustered). Reconstructed depth of untextured paint
  /// is a noisy, slanted guess while its confident points (edges, shadows, texture) are right,
  /// and the door normal is read from the line. Ignored when fewer than min_points pass.
  double min_door_fit_confidence = 0.3;
  /// Beyond the thesis: the door line's score truncation (DoorLineOptions::score_threshold_m)
  /// follows the depth's noise: s = clamp(score_noise_sigmas * local noise, door.score_threshold_m,
  /// door.inlier_threshold_m), the local noise being the robust spread of the second differences
  /// of the cloud along image rows (8 px apart, along the viewing direction), which a plane does
  /// not have. Exact depth gets the tight truncation that keeps the door from a line tilted onto a
  /// frame; reconstructed depth gets t: its errors are correlated over more than 8 px, so the local
  /// spread sees 0.4-1.1 of the door's residual noise on the door suite (paint-lever-lock: 2.0 mm
  /// local, 5.1 mm on the door), and a truncation below ~3 door sigmas picks a dense noisy strip
  /// (paint-lever-lock's normal 4.3 deg at s = 6 mm, 2.1 deg at t). Hence 8 local sigmas: any
  /// local noise above 1.25 mm keeps t. 0 = door.score_threshold_m as given.
  double score_noise_sigmas = 8.0;
  /// FitHandleBox's front_trim_fraction: the front face at the 99.5 % quantile of the handle
  /// points' offsets from the door (depth outliers in front do not push it out).
  double box_front_trim_fraction = 0.005;
  /// FitHandleBox's round_ratio: a near-round handle takes the horizontal door direction as its
  /// long axis (the ground truth's convention); 1 = always the principal direction (the thesis).
  double box_round_ratio = 0.9;
  /// Cell of the grid on the box face parallel to the door used for fill_fraction.
  double fill_cell_m = 0.002;

  /// False with a sentence in *error when any value is out of range.
  bool IsValid(std::string* error) const;

  /// The thesis' method alone: one least-squares refinement on the inliers within t, the exact
  /// top-and-bottom-row test, the largest remaining component whatever its offset, no merging,
  /// growing or speck rejection.
  static HandleOptions Thesis();
};

enum class HandleStatus {
  kFound,          ///< a handle and its box
  kEmptyInput,     ///< fewer than min_points finite points
  kNoDoor,         ///< no vertical plane holds min_door_inlier_fraction of the points
  kSingleCluster,  ///< one cluster only: the handle cannot be told from the door at this depth
  kNoHandle,       ///< clusters exist, but every candidate component was removed or too small
};

/// "found", "empty_input", "no_door", "single_cluster", "no_handle".
const char* ToString(HandleStatus status);

/// How sure the result is (beyond the thesis).
struct HandleConfidence {
  int n_points = 0;  ///< handle points in the box
  /// Distance along the door normal from the door cluster's mode to the handle cluster's mode.
  double separation_m = 0.0;
  /// Kernel density at the lowest point between the door and handle modes divided by the handle
  /// mode's density: 0 = perfectly separated, 1 = no valley at all.
  double valley_ratio = 1.0;
  /// Fraction of fill_cell_m cells of the box face parallel to the door that hold a handle point.
  double fill_fraction = 0.0;
  double door_inlier_fraction = 0.0;  ///< RANSAC inliers / finite points
  int n_speck_points = 0;             ///< points cut off as specks
  int n_merged_components = 0;        ///< components merged into the largest one
  int n_grown_points = 0;             ///< door-cluster points taken as the handle's base
  int door_behind_steps = 0;          ///< times the door line moved to a farther structure
  double door_noise_m = 0.0;          ///< robust std of the door's residuals (DoorLine)
  double local_noise_m = 0.0;         ///< the depth's local noise (score_noise_sigmas)
  double score_threshold_m = 0.0;     ///< the door line's score truncation used
  int n_door_fit_points = 0;          ///< points the door line was fitted to
  /// The excess offset band grown into (from the door, metres); 0, 0 when none.
  double grow_band_m[2] = {0.0, 0.0};
  /// The door line's refinement against the images (refined = false: not given the scan, too
  /// few edge pixels near the door, a more precise cloud, or turned off).
  DoorViewRefinement door_views;
};

struct HandleTimings {
  double door_ms = 0.0;        ///< step 1 (with gathering the finite points)
  double mean_shift_ms = 0.0;  ///< step 2
  double components_ms = 0.0;  ///< step 3 (with merging and specks)
  double box_ms = 0.0;         ///< step 4 (with the confidence figures)
};

struct HandleResult {
  HandleStatus status = HandleStatus::kEmptyInput;
  std::string detail;  ///< one sentence on why, when not found
  OrientedBox box;     ///< base frame; axes rows long, second, door normal toward the camera
  /// Unit, horizontal, toward the camera; valid from kSingleCluster on (zero before).
  Eigen::Vector3d door_normal_base = Eigen::Vector3d::Zero();
  double door_offset_m = 0.0;  ///< the door plane is {p : door_normal_base . p = door_offset_m}
  int n_points = 0;            ///< handle points (= confidence.n_points)
  HandleConfidence confidence;
  cv::Mat handle_mask;  ///< CV_8U, cloud size, 255 on handle pixels, all 0 unless found
  cv::Mat cluster_ids;  ///< CV_32S, cloud size, mode index per pixel, -1 without a point
  std::vector<double> cluster_offsets_m;  ///< mode offsets from the door plane, ascending
  std::vector<int> cluster_counts;
  int door_cluster = -1;
  int handle_cluster = -1;
  int n_finite_points = 0;
  HandleTimings timings;

  bool found() const { return status == HandleStatus::kFound; }
};

/// The handle finder for a loop (the daemon): it keeps its buffers, and reuses *result's images,
/// between calls, so same-size clouds cost no allocation after the first. Not thread-safe: one
/// finder per thread.
class HandleFinder {
 public:
  /// Throws std::invalid_argument when the options are invalid.
  explicit HandleFinder(const HandleOptions& options = {});

  /// FindHandle into *result (the previous call's result, images included, is overwritten).
  /// `confidence`: empty, or the depth's confidence per pixel (CV_32F, cloud size, 0..1, as
  /// DepthResult::confidence); see HandleOptions::min_door_fit_confidence. Throws
  /// std::invalid_argument for a confidence of another type or size. `views`: null, or the scan
  /// the cloud was reconstructed from (its reference view is the cloud's), for
  /// HandleOptions::door_views.
  void Find(const cv::Mat& points_base_m, const Eigen::Vector3d& camera_position_base_m,
            HandleResult* result, const cv::Mat& confidence = cv::Mat(),
            const Scan* views = nullptr);

  const HandleOptions& options() const { return options_; }

 private:
  HandleOptions options_;
  std::vector<int> pixel_;  // finite point k sits at pixel index pixel_[k]
  std::vector<Eigen::Vector2f> xy_, behind_, door_xy_;
  std::vector<float> offset_;
  std::vector<int> queue_, frontier_, bins_;
  std::vector<char> flags_;
  std::vector<Eigen::Vector3f> handle_points_;
  std::vector<float> noise_scratch_;
  MeanShiftResult mean_shift_;
  cv::Mat component_ids_, handle_pixels_;
  std::vector<ComponentStats> stats_;
};

/// Localizes the door handle in an organized base-frame cloud (thesis 2.3, steps 1-4).
/// `camera_position_base_m` orients the door normal toward the camera; `confidence` and `views`
/// as in HandleFinder::Find.
/// Throws std::invalid_argument when points_base_m is neither empty nor CV_32FC3 or the options
/// are invalid;
/// every data-dependent failure (empty, all-NaN, no door, ...) is a status, never an exception.
HandleResult FindHandle(const cv::Mat& points_base_m, const Eigen::Vector3d& camera_position_base_m,
                        const HandleOptions& options = {}, const cv::Mat& confidence = cv::Mat(),
                        const Scan* views = nullptr);

}  // namespace armeye
