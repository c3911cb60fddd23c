// Object segmentation from appearance and geometry (thesis chapter 3): every object on the
// table, found without user input, cut out of the reference view.
//
// Pipeline (figure 3.1): features (features.hpp) -> seeds from the supporting plane
// (SeedMethod::kPlane, default; DetectSeedsOnPlane) or from closed contours of depth edges and
// negative-curvature creases (3.3, SeedMethod::kContours; DetectSeeds) -> for each seed, object and
// background models (3.4: colour histograms, a 5-component GMM on texture, a 2-component GMM on
// curvature) and the Mahalanobis-like pairwise term (3.5) -> one binary graph cut per object with
// GridMaxFlow (seeds as hard constraints) -> an instance label map, per-object clouds and boxes.
//
// Inputs: SegmentInput (reference appearance image, reference depth in metres with NaN unknown,
// optionally the depth's per-pixel confidence, the camera the depth is on, T_base_camera) and
// SegmentParams. Outputs: SegmentResult. Pure
// computation, no I/O; Segment() is thread-safe (no shared state). Bad input (sizes, types,
// invalid parameters) throws std::invalid_argument with one line naming it.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "armeye/core/camera.hpp"
#include "armeye/core/cloud.hpp"
#include "armeye/perception/features.hpp"
#include "armeye/perception/maxflow_grid.hpp"

namespace armeye {

/// How the object seeds are found (3.3 and beyond).
enum class SeedMethod : int {
  /// Thesis 3.3: enclosed regions of the Kittler-Illingworth depth-edge / crease contours.
  kContours = 0,
  /// Supporting plane: a robust (MSAC) dominant plane of the organized cloud (and further large
  /// support planes), points above it by a noise-scaled margin are object candidates, split into
  /// objects by the same depth-edge / crease boundaries as kContours and by connectivity, filtered
  /// by size. Finds objects whose base contour stays open in reconstructed depth.
  kPlane = 1,
};

/// Every parameter of the chapter-3 pipeline. T and nu (omega of eq. 3.34) are learned (3.6,
/// `armeye learn`); the rest are engineering constants with the values used in docs/seg.md.
struct SegmentParams {
  // --- energy, eq. 3.34 ---
  double T = 0.05;  ///< temperature: the pairwise term is weighted by 1/T
  double nu = 4.0;  ///< scale of the Mahalanobis-like distance in the pairwise exponent
  FeatureOptions features;
  // --- region models, 3.4 ---
  int histogram_bins = 8;        ///< bins per colour channel (gray: 4x as many)
  double histogram_prior = 0.5;  ///< pseudo-count added to every bin
  int texture_dims = 3;          ///< leading principal components of the texture bank
  int texture_components = 5;    ///< GMM components on texture
  int curvature_components = 2;  ///< GMM components on curvature
  int gmm_max_samples = 3000;
  int gmm_iterations = 12;
  /// Background models use the background seed within this many pixels of the object's region
  /// (0 = the whole background seed).
  int background_window_px = 80;
  // --- seeds, 3.3 ---
  double boundary_dilate_px = 2.0;  ///< closes gaps in the thresholded boundary map
  double band_px = 10.0;  ///< width of the unknown band around a seed (the dilated contour)
  int min_seed_px = 120;  ///< smaller enclosed regions are noise
  double max_seed_fraction = 0.2;    ///< larger regions (table, walls) are background
  double min_depth_gradient = 0.01;  ///< floor on the depth-gradient threshold (relative / px)
  double min_neg_curvature = 0.01;   ///< floor on the negative-curvature threshold
  double seed_erode_px = 1.0;        ///< seeds shrink by this much (keeps them off the edge)
  /// Boundary fragments (8-connected) smaller than this are depth noise and dropped (0 = keep).
  int min_boundary_px = 40;
  /// Median filter (3 or 5; 1 = off) of the depth before its gradient and curvature; reconstructed
  /// depth comes in plane-sweep steps that would otherwise read as edges.
  int depth_median_ksize = 5;
  SeedMethod seed_method = SeedMethod::kPlane;  ///< params.yaml `seed_method`: 0 contours, 1 plane
  // --- supporting-plane seeds (SeedMethod::kPlane) ---
  int plane_iterations = 300;    ///< MSAC hypotheses per plane
  int plane_sample_step_px = 4;  ///< the plane is fitted on every n-th pixel in x and y
  /// MSAC inlier threshold at 1 m depth, scaled by z^2 (stereo depth noise grows as z^2).
  double plane_inlier_m = 0.006;
  /// Candidate margin: a point is above the plane when its height exceeds
  /// max(plane_min_height_m, plane_height_sigmas * sigma(z)), sigma(z) = sigma_1m z^2 estimated
  /// robustly (MAD) from the plane's inliers.
  double plane_height_sigmas = 3.0;
  double plane_min_height_m = 0.004;
  double plane_max_height_m = 0.5;  ///< higher points (walls, people) are not tabletop objects
  /// Further support planes (a tilted board): fitted on the candidates, kept when their largest
  /// connected inlier region covers this much surface (m^2, from each pixel's footprint on the
  /// plane; 0 = the dominant plane only). Larger than a tabletop object's face.
  double plane_support_min_area_m2 = 0.03;
  int plane_max_planes = 2;  ///< dominant plane included
  /// The candidate's boundary cut from the same edge / crease map as kContours (dilated by this
  /// much) before the connected components; < 0 = connectivity alone.
  double plane_split_dilate_px = 2.0;
  /// Touching objects joined by a neck: a candidate region whose erosion falls into pieces each
  /// at least this many times fatter (maximum distance to the region's edge) than the erosion
  /// depth is split into one seed per piece (watershed on the distance transform); 0 = off.
  double plane_neck_ratio = 2.0;
  int plane_neck_min_core_px =
      300;  ///< a piece of the eroded region smaller than this is no object
  /// Two seeds whose facing zone (pixels within plane_merge_gap_px of both) has fewer than this
  /// fraction of depth-edge or concave-crease pixels are one object (a convex rim) and merge;
  /// 0 = off.
  double plane_merge_max_edge_fraction = 0.35;
  double plane_merge_gap_px = 6.0;
  /// Rim rule of the merge: two seeds whose facing zone is convex on average (mean signed
  /// curvature > plane_merge_rim_min_curvature) with few concave creases (as above) are one
  /// object split at a rim when fewer than this fraction of the zone is a depth edge (a rim's far
  /// side is a depth step; across an occlusion between two objects the zone is flat, curvature 0).
  /// <= plane_merge_max_edge_fraction = off.
  double plane_merge_rim_max_edge_fraction = 0.6;
  double plane_merge_rim_min_curvature = 0.001;
  /// The bend of two seeds: the larger of their mean curvatures over their pixels within
  /// 2 plane_merge_gap_px of the other. Pairs whose bend is not above plane_merge_min_bend never
  /// merge (one box resting on another: concave on both sides); rims whose bend is above
  /// plane_merge_rim_min_bend merge before the other pairs; a pair whose zone is
  /// plane_merge_max_edge_fraction or more concave crease never ends in one group (the insides
  /// of two touching mugs stay apart once each joined its own outside; docs/seg.md).
  double plane_merge_min_bend = 0.0;
  double plane_merge_rim_min_bend = 0.01;
  /// A seed whose lowest pixels (5th percentile of the height above the dominant plane) stand
  /// higher than plane_merge_float_m, whose ring (gap to 3 gap px around it) is at least
  /// plane_merge_front_ring_fraction candidates and which is nearer the camera than the seed
  /// holding most of that ring joins that seed: a part in front of its body (a mug's handle).
  /// plane_merge_float_m 0 = off.
  double plane_merge_float_m = 0.01;
  double plane_merge_front_ring_fraction = 0.85;
  double plane_merge_front_min_share = 0.2;  ///< of the ring held by that seed
  /// ... and whose median height exceeds that of the seed's ring pixels by less than this (an
  /// apple standing in a bowl rises above it).
  double plane_merge_front_max_rise_m = 0.03;
  /// Seeds holding two box tops of different heights are split (seen from above: flat plateaus
  /// of the largest height above the dominant plane on a grid of plane_plateau_cell_m cells,
  /// grouped by height where they rise by plane_plateau_min_step_m or more, each group's eroded
  /// plateaus covering plane_plateau_min_area_m2, the lower ones not walled in; docs/seg.md,
  /// session 12). plane_plateau_cell_m 0 = off.
  double plane_plateau_cell_m = 0.005;
  double plane_plateau_min_area_m2 = 0.0003;
  double plane_plateau_min_step_m = 0.01;
  /// Support-plane inliers farther than this from every candidate are hard background too
  /// (< 0 = off: background only by band_px, as kContours). Keeps the cut off shadows beside the
  /// objects; 5 px is the training half's best (4 px loses the objects' bases and, in the
  /// synthetic boxes test, each box's outer 4 px; docs/seg.md).
  double plane_background_gap_px = 5.0;
  /// The gap is measured from the candidates grown by the pixels higher than this above the plane
  /// (metres) within plane_background_low_reach_px of them and connected to them: the low rims of
  /// flat objects (rocks in sand) stay free. 0 = off (the default: on the suite's test half F1
  /// 0.9397 -> 0.9442, boundary 3.23 -> 2.98 px at 0.002 / 6 px, but the training half's F1
  /// 0.9562 -> 0.9551, precision 0.960 -> 0.956, its rocks-sand-1 bleeding; docs/seg.md).
  double plane_background_low_height_m = 0.0;
  double plane_background_low_reach_px = 6.0;
  /// A candidate region (after the split, before the size filter) whose mean depth confidence
  /// (SegmentInput::confidence; empty = 1 everywhere) is below this seeds no object: speckled or
  /// untextured depth standing off the plane (far table edges, shadow rims). 0 = off. 0.93 is the
  /// low end of the plateau [0.93, 0.96] of the suite's training half (docs/seg.md).
  double seed_min_confidence = 0.93;
  // --- pairwise, 3.5 ---
  int texture_offset_px = 3;  ///< texture samples taken this far on each side of an edge
  /// rho's depth component abs(z_i - z_j) (eq. 3.31); false = 0.
  bool pairwise_depth = true;
  /// rho's curvature component, the max negative curvature of the pair (eq. 3.32); false = 0.
  /// Off by default: the curvature comes from a (2 curvature_half_window_px + 1)^2 neighbourhood,
  /// so a crease lowers the n-links over a band that wide on both sides of it and the cut slides
  /// off the outline into it (training half, reconstructed depth: F1 0.940 -> 0.946, precision
  /// 0.933 -> 0.945; with ground-truth depth too: F1 0.939 -> 0.947; docs/seg.md).
  bool pairwise_curvature = false;
  // --- output ---
  bool keep_seed_component = true;  ///< keep only the part of a cut connected to its seed
  /// Objects whose final region (after overlaps) has fewer pixels are dropped (specks; 0 = keep),
  /// and holes of a cut with fewer pixels join it (plane seeds; pinholes of speckled depth).
  int min_object_px = 400;

  /// False with a sentence in *error (may be null) when a value is out of range.
  bool IsValid(std::string* error) const;
};

/// Sets one parameter by name (the keys of SegmentParamsToKeyValues). False with a sentence when
/// the key is unknown or the value out of type range. Used to read params.yaml in the CLI.
bool SetSegmentParam(SegmentParams* params, const std::string& key, double value,
                     std::string* error);
/// Every scalar parameter as (key, value), in a stable order (params.yaml).
std::vector<std::pair<std::string, double>> SegmentParamsToKeyValues(const SegmentParams& params);

struct SegmentInput {
  cv::Mat image;    ///< 8-bit gray or BGR, camera size (Scan::ReferenceAppearance())
  cv::Mat depth_m;  ///< CV_32F metres, camera size, NaN or <= 0 = unknown
  /// Optional CV_32F in [0, 1], camera size: the depth's per-pixel confidence (DepthResult::
  /// confidence). Empty = every valid depth pixel fully confident (ground truth, RGB-D).
  cv::Mat confidence;
  PinholeCamera camera;
  Eigen::Isometry3d T_base_camera = Eigen::Isometry3d::Identity();  ///< camera -> base
};

/// Label of the background seed in SeedResult::seeds.
inline constexpr std::uint16_t kBackgroundSeed = 65535;

struct SeedResult {
  cv::Mat seeds;     ///< CV_16U: 0 unknown, 1..N object seeds, kBackgroundSeed background
  cv::Mat boundary;  ///< CV_8U 255 = depth edge or crease (before dilation)
  double depth_gradient_threshold = 0.0;  ///< Kittler-Illingworth (with the floor)
  double curvature_threshold = 0.0;
  int objects = 0;
  // SeedMethod::kPlane only (camera frame: n . p + d = 0, n toward the camera, d > 0).
  std::vector<Eigen::Vector4d> planes_camera;  ///< support planes, dominant first
  double plane_sigma_1m_m = 0.0;               ///< robust height noise of the dominant plane at 1 m
  cv::Mat candidates;  ///< CV_8U 255 = above the support by the margin (before splitting)
};

/// Object seeds and background (3.3) from the depth-gradient map, the signed curvature and the
/// depth validity (CV_8U). Thresholds by Kittler-Illingworth, boundaries combined and dilated,
/// enclosed regions filtered by size, background = outside every seed's dilated contour.
SeedResult DetectSeeds(const cv::Mat& depth_gradient, const cv::Mat& curvature,
                       const cv::Mat& depth_valid, const SegmentParams& params);

/// Object seeds from the supporting plane (SeedMethod::kPlane): `depth_m` the (smoothed) depth the
/// gradient and curvature came from, on `camera`. Support planes by MSAC on the organized cloud
/// (deterministic: a fixed random stream), refined by least squares on their inliers; candidates
/// = valid pixels higher than the noise-scaled margin above the dominant plane (and below
/// plane_max_height_m) that are not on a further support plane; the edge / crease boundary of
/// 3.3 (thresholds as DetectSeeds) removed from them; connected regions between min_seed_px and
/// max_seed_fraction become seeds, eroded by seed_erode_px; background as DetectSeeds (plus
/// support inliers away from the candidates when plane_background_gap_px >= 0). With a
/// `confidence` (CV_32F 0..1 of the features' size; empty = fully confident) a region whose mean
/// confidence is below seed_min_confidence seeds nothing. No plane (fewer than 3 valid samples)
/// gives no object seed. A confidence of another size or type throws std::invalid_argument.
SeedResult DetectSeedsOnPlane(const cv::Mat& depth_m, const PinholeCamera& camera,
                              const cv::Mat& depth_gradient, const cv::Mat& curvature,
                              const cv::Mat& depth_valid, const SegmentParams& params,
                              const cv::Mat& confidence = cv::Mat());

/// Everything computed once per scene.
struct SceneFeatures {
  cv::Mat appearance;       ///< ComputeAppearance
  cv::Mat texture;          ///< CV_32FC(texture_dims), full size, PCA of the bank
  cv::Mat curvature;        ///< signed kappa
  cv::Mat curvature_valid;  ///< CV_8U
  cv::Mat normals;          ///< CV_32FC3 least-squares normals (camera frame, toward the camera)
  cv::Mat depth_m;
  cv::Mat depth_smoothed_m;  ///< depth after SegmentParams::depth_median_ksize (geometry input)
  cv::Mat depth_gradient;
  cv::Mat points_base;  ///< CV_32FC3 organized, base frame, NaN unknown
};

/// One object's binary problem on its region of interest: the ingredients of eq. 3.34 that do not
/// depend on omega, so graph cuts and energies for any (T, nu) are cheap (learning, 3.6).
struct ObjectProblem {
  int seed_id = 0;          ///< the object's label in SeedResult::seeds
  cv::Rect roi;             ///< in the image
  cv::Mat cost_object;      ///< CV_32F roi: sum over features of -ln P(d | object) (eq. 3.23)
  cv::Mat cost_background;  ///< CV_32F roi: the same for the background
  cv::Mat hard;             ///< CV_8U roi: 0 free, 1 object seed, 2 background (hard constraints)
  /// CV_32FC4 roi: rho^T S^-1 rho of the edges to the neighbours in directions 4..7 of
  /// maxflow_grid.hpp (right, down-left, down, down-right); eq. 3.30's exponent numerator.
  cv::Mat distance;
  cv::Matx44d S_rho;  ///< eq. 3.33, from pairs inside the seed regions

  /// The s-t graph of eq. 3.34 (source = object): t-links = unaries (hard pixels: K = 1 + the
  /// largest sum of a pixel's n-links), n-links = exp(-D / nu) / |q_i - q_j| / T.
  GridGraph8<float> BuildGraph(double T, double nu) const;
  /// Energy (eq. 3.34) of an object mask on the roi (CV_8U non-zero = object), hard constraints
  /// not counted.
  double Energy(const cv::Mat& object_mask, double T, double nu) const;
};

/// The per-scene state: features, seeds and one problem per seed.
struct ScenePreparation {
  SceneFeatures features;
  SeedResult seeds;
  std::vector<ObjectProblem> objects;
  std::vector<std::pair<std::string, double>> timings_s;  ///< stage -> seconds
};

/// Features, seeds, models and pairwise distances (everything before the cuts).
ScenePreparation PrepareScene(const SegmentInput& input, const SegmentParams& params);

/// Minimum cut of one object's problem for omega = (T, nu): CV_8U roi mask (255 = object).
cv::Mat CutObject(const ObjectProblem& problem, double T, double nu, GridMaxFlow<float>* solver);

struct SegmentedObject {
  int id = 0;  ///< label in SegmentResult::labels
  int pixels = 0;
  int seed_pixels = 0;
  cv::Rect bbox_px;
  Eigen::Vector3d centroid_base_m = Eigen::Vector3d::Zero();  ///< mean of the valid points
  OrientedBox box_base;  ///< PCA box of the object's points in the base frame
  int points = 0;        ///< pixels with valid depth
  double energy = 0.0;   ///< eq. 3.34 of the cut
};

struct SegmentResult {
  cv::Mat labels;  ///< CV_16U, 0 = background, 1..N objects
  SeedResult seeds;
  cv::Mat points_base;  ///< CV_32FC3 organized, base frame (for per-object clouds)
  std::vector<SegmentedObject> objects;
  std::vector<std::pair<std::string, double>> timings_s;
  double total_seconds = 0.0;
};

/// The whole chapter-3 pipeline: PrepareScene, one cut per object, overlaps resolved by the
/// unary log-likelihood ratio, objects relabelled 1..N in seed order.
SegmentResult Segment(const SegmentInput& input, const SegmentParams& params);

}  // namespace armeye
