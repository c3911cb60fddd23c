// One-click object segmentation (thesis chapter 4): an operator or a grasp planner points at one
// pixel of the reference view and gets that object.
//
// Method (4.1-4.4): the seed pixel's 3-D point; object seed = the points within
// `object_seed_radius_m` of it, background seed = the points in a ring between two spheres around
// it. Then iterate: region models (Gaussian kernel density estimates of appearance, texture and
// curvature, and the ellipsoid model of 4.3 fitted by Li and Griffiths' method, ellipsoid.hpp),
// a learned pseudo-distance per junction type (distance metric learning, dml.hpp, on
// rho_ij = [appearance, texture, |z_i - z_j|, 1 - |n_i . n_j|] with randomized-Hough normals,
// normals.hpp), one graph cut (eq. 4.4 pairwise, GridMaxFlow), and the cut becomes the next
// iteration's regions, until the labels stop changing or the iteration limit. Two failures the
// thesis reports are detected and recovered: the region collapsing to nothing (figure 4.11) and
// the region growing without converging (figure 4.12); the result says what happened.
//
// Also the baselines: chapter 3 as in thesis table 4.2 (the automatic pipeline of segment.hpp,
// the object under the seed; where it found none, its energy from the one-click seeds, one cut)
// and, on the same single-point initialisation, Bjorkman and Kragic (2010): three labels (object,
// dominant plane, background), Gaussian position/disparity object model, colour models, Potts
// smoothness, alpha-expansion graph cuts, iterated.
//
// Inputs: SegmentInput (the same as the chapter-3 Segment(); its optional depth confidence goes
// to the chapter-3 pipeline whole and into the work window cropped with the image and depth),
// the seed pixel (u, v) and OneClickOptions. Output: OneClickResult (object mask, points, box,
// learned matrices, iteration history). Pure computation, no I/O; SegmentAtPixel is thread-safe (no
// shared state). Bad input throws std::invalid_argument with one line naming it: invalid options,
// image/depth/confidence/ camera mismatch, a seed outside the image, or no valid depth within
// seed_search_px of the seed (a click on a depth hole seeds at the nearest pixel with depth,
// reported in the result).
#pragma once

#include <array>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "armeye/core/cloud.hpp"
#include "armeye/perception/dml.hpp"
#include "armeye/perception/ellipsoid.hpp"
#include "armeye/perception/normals.hpp"
#include "armeye/perception/segment.hpp"

namespace armeye {

/// Which energy segments the clicked object.
enum class OneClickMethod {
  kChapter4,  ///< thesis chapter 4: KDE + ellipsoid unaries, learned metric, iterated
  kChapter3,  ///< the chapter-3 pipeline's object at the seed (else its energy from the click)
  kBk2010     ///< Bjorkman and Kragic (2010): object / dominant plane / background
};

/// "ch4", "ch3", "bk2010".
const char* OneClickMethodName(OneClickMethod method);
/// Parses OneClickMethodName's strings; false for anything else.
bool ParseOneClickMethod(const std::string& name, OneClickMethod* method);

/// Every parameter of the one-click methods. Distances in metres, image sizes in pixels.
struct OneClickOptions {
  OneClickMethod method = OneClickMethod::kChapter4;
  // --- initialisation, 4.1 (figure 4.1) ---
  /// Object seed: points this close to the seed point (thesis 4.1 gives no value; 2.5 cm chosen
  /// on the suite's training split, docs/seg.md: 1.5 cm sampled one face and under-segmented).
  double object_seed_radius_m = 0.025;
  /// > 0: chapter 4's object seed radius in place of object_seed_radius_m (which the chapter-3
  /// fallback and Bjorkman-Kragic keep); 0: object_seed_radius_m. Chapter 4 clips the seed's
  /// support disk (support_seed_clip_share), so its seed can reach further down an object than
  /// the baselines' (Bjorkman-Kragic loses at 2.75 cm). 2.75 cm chosen on the whole suite
  /// (2.5 / 2.65 / 2.75 / 2.9 cm: ch4 F1 0.901 / 0.902 / 0.908 / 0.908, docs/seg.md).
  double ch4_object_seed_radius_m = 0.0275;
  double background_inner_m = 0.12;  ///< background seed ring: outside this sphere ...
  double background_outer_m = 0.15;  ///< ... and inside this one
  double crop_margin_px = 12;        ///< the work window is the outer sphere's image + this
  /// No valid depth within 2 px of the click: seed at the nearest pixel with depth this close
  /// (0 = never; the click is then rejected).
  int seed_search_px = 10;
  // --- energy, eqs. 4.1 and 4.4 ---
  double T = 1.4e-2;  ///< the thesis' value
  double nu = 0.1;    ///< tuned on the suite's training split (thesis 0.003; docs/seg.md)
  int max_iterations = 12;
  /// Converged when fewer than this share of the object's pixels change label in an iteration.
  double converged_fraction = 0.01;
  // --- features ---
  FeatureOptions features;     ///< appearance, texture bank, least-squares curvature/normals
  int texture_dims = 3;        ///< leading principal components of the texture bank
  int texture_downsample = 4;  ///< the texture bank runs on a grid this much coarser
  int depth_median_ksize = 5;  ///< median of the depth before curvature and normals (1 = off)
  HoughNormalOptions normals;  ///< Boulch-Marlet normals for theta (eq. 4.11)
  // --- region models, 4.2 and 4.3 ---
  int kde_bins = 32;                ///< bins per dimension of the binned kernel density estimates
  double kde_bandwidth_bins = 1.0;  ///< Gaussian kernel sigma in bins
  int kde_max_samples = 20000;
  /// Li-Griffiths fit; the k search starts at k_max = 6 (tuned on the training split, docs/seg.md):
  /// the largest k is the flattest ellipsoid allowed, and a blob-like model lets a region seeded
  /// on one face grow over the rest of a small object.
  EllipsoidFitOptions ellipsoid = [] {
    EllipsoidFitOptions e;
    e.k_max = 6.0;
    return e;
  }();
  /// Weight of the ellipsoid log-likelihood ratio in the unary (1 = as eq. 4.2 sums them).
  double ellipsoid_weight = 1.0;
  /// Floor on sigma_al of eq. 4.6 as a share of |min F| (0 = the thesis' plain estimate).
  double ellipsoid_min_sigma_fraction = 1.0;
  /// Each feature's |log-likelihood ratio| is clamped to this (robust tails).
  double max_feature_llr = 10.0;
  int background_window_px = 60;  ///< background models from the background region this close
  // --- supporting plane (beyond the thesis; Bjorkman-Kragic model it as a label) ---
  /// Points within this distance of the supporting plane, or below it, are never the object and
  /// are background samples of the first iteration's models (0 = no plane, the thesis' method).
  /// 4 mm chosen on the suite's training split (3-5 mm within 0.001 F1, docs/seg.md). The plane:
  /// RANSAC on the points inside the outer sphere outside the object seed, accepted only with
  /// its normal within support_max_tilt_deg of the base frame's +z, the seed point more than
  /// support_inlier_m above it (the clicked face is never the support) and at least
  /// support_min_ring_share of the background ring's points within support_fit_m of it (the
  /// support reaches beyond the object; a plane through one of its faces does not).
  double support_inlier_m = 0.004;
  double support_max_tilt_deg = 45.0;
  double support_min_ring_share = 0.2;
  /// RANSAC inlier threshold (at most support_inlier_m): tighter than the band, so no plane
  /// between the support and the top of a flat object (a 1 cm saucer) holds both.
  double support_fit_m = 0.0025;
  /// 1: locally optimised RANSAC for the support (Chum, Matas and Kittler 2003): every
  /// hypothesis is replaced by two least-squares refits on its inliers before the acceptance
  /// test and the count, so a three-point hypothesis of the table tilted by the depth noise is
  /// judged as the table; 0: the hypotheses as drawn. On by default (suite, docs/seg.md:
  /// clutter-5 object 1 F1 0.60 -> 0.96, mean +0.003).
  int support_lo_ransac = 1;
  /// > 0: when no plane passes the ring test (an object on a raised platform whose top lies
  /// inside the inner sphere), the plane holding at least this share of the points inside the
  /// inner sphere (outside the object seed) within support_fit_m, with the same tilt and
  /// seed-height tests, is the support; only its band (within support_inlier_m on either side)
  /// is never the object, not what lies below it. 0 = off. Beyond the thesis; 0.35 chosen on the
  /// whole suite (0.2 and 0.35 give the same F1: off-plane-3 object 2, the box on the shelf,
  /// 0.74 -> 0.95; docs/seg.md, session 11).
  double support_near_min_share = 0.35;
  /// > 0: the object seed loses its points lower than min(support_inlier_m, this share of the
  /// seed point's height) above the supporting plane (kept whole when nothing connected to the
  /// seed pixel is left); they stay free pixels, only the first models do not learn them as the
  /// object. The sphere around the top of an object lower than object_seed_radius_m (a pen lying
  /// on the table, a rock half in the sand) holds a disk of the support. 0: the whole seed. 0.5
  /// chosen on the suite (0.25 / 0.5 / 1 within 0.0003 F1; off -> 0.5: mean +0.013, docs/seg.md).
  double support_seed_clip_share = 0.5;
  /// > 0: the supporting plane's band for a click is min(support_inlier_m,
  /// support_seed_clip_share x the seed point's height above the plane), and a plane is accepted
  /// as the support when that band is at least this (the seed then lies above the band); 0: the
  /// band is support_inlier_m and the seed must lie above it. A card 2 mm high lies inside the
  /// 4 mm band: its table was refused and a plane tilted through the card taken instead. Beyond
  /// the thesis; 1 mm chosen on the whole suite (0.75 / 1 mm: ch4 F1 0.9414 / 0.9418, the card
  /// 0.66 -> 0.87 / 0.90, no other object changes; docs/seg.md, session 12).
  double support_min_band_m = 0.001;
  /// > 0: inside the object seed's sphere the supporting plane's band is hard background too
  /// where it lies farther than this from the object seed left by support_seed_clip_share (in
  /// the image, at the seed's depth): the table disk the sphere round the top of a pen holds,
  /// which the clip leaves free. A rock's own low rim lies next to its clipped seed and stays
  /// free. 0 = off: the sphere is free of the band. Beyond the thesis; 6 mm chosen on the whole
  /// suite (5 / 6 / 8 mm: ch4 F1 0.9432 / 0.9432 / 0.9424; below 6 mm the rocks lose their low
  /// rims; docs/seg.md, session 12).
  double support_seed_gap_m = 0.006;
  /// 1: the ellipsoid (4.3) is fitted to the region's points and their feet on the supporting
  /// plane (an object standing on it reaches down to it), so a region seeded on an object's top
  /// gets a model over its full height; 0: to the region's points alone (the thesis). Off: it
  /// mends the regions stuck on a top face but takes in the object below a stacked one (train
  /// half +0.019 F1, test half -0.021, docs/seg.md).
  int ellipsoid_support_feet = 0;
  /// Factor on the eq. 4.4 n-link weight of the edges whose junction type is concave (figure
  /// 4.4; 1 = the thesis). An object's contact with the support and with a touching neighbour
  /// is concave, its own faces meet convexly: a cheaper concave edge lets the region run down a
  /// cylinder's side to the table and stop at the neighbour. Beyond the thesis; chosen on the
  /// whole suite: 0.5 in session 9 (1 / 0.7 / 0.5 / 0.35 / 0.2: F1 0.892 / 0.898 / 0.901 / 0.884
  /// / 0.865; below 0.35 the region encloses the neighbours, whose table contact is cheap), 0.6
  /// with session 10-11's plane seeds and supports (0.4 / 0.5 / 0.6 / 0.65 / 0.7: 0.9371 /
  /// 0.9378 / 0.9392 / 0.9391 / 0.9390; docs/seg.md, session 11).
  double concave_weight_scale = 0.6;
  /// > 0: an edge whose ends' smoothed depths differ by more than this (an occluding contour:
  /// one object in front of another) has its eq. 4.4 n-link weight times depth_step_weight_scale.
  /// Beyond the thesis; 0 = off. 2 cm chosen on the whole suite (off / 0.5 / 1 / 1.5 / 2 / 3 cm:
  /// ch4 F1 0.908 / 0.908 / 0.910 / 0.910 / 0.912 / 0.912, docs/seg.md).
  double depth_step_m = 0.02;
  double depth_step_weight_scale = 0.1;  ///< factor of the depth-step edges, in (0, 1]
  /// > 0: the other objects' chapter-3 seeds are hard background (beyond the thesis). The
  /// supporting-plane seeds of 3.3 on the window (DetectSeedsOnPlane with the `ch3` parameters,
  /// max_seed_fraction scaled from the image to the window): a seed holding at least this share of
  /// the object seed's pixels is the clicked object's (a toy's head and body, split at their
  /// crease, both reach into the seed sphere), every other seed is another object (a touching or
  /// stacked neighbour, kept apart by its depth edges and creases) and never the object outside
  /// the object seed. 0 = off. 0.02 chosen on the whole suite (docs/seg.md, session 10).
  double other_seed_min_share = 0.02;
  /// > 0 (with other_seed_min_share > 0): a seed reaching into the object seed (holding at least
  /// other_seed_min_share of it) that has more than this many times the pixels of the seed holding
  /// most of the object seed is another object's (a larger neighbour the sphere reaches into: the
  /// book lying on the clicked one), and the object seed is cut where it crosses into it (its
  /// part connected to the seed pixel is kept; nothing is cut when none would be left). 0 = off.
  /// Beyond the thesis; 3 chosen on the whole suite (2 / 3 / 5 give the same F1: stacked-2
  /// object 1 0.37 -> 0.64, nothing else changes; docs/seg.md, session 11).
  double other_seed_max_size_ratio = 3.0;
  /// 1 (with other_seed_min_share > 0): the first iteration's region, which the first models
  /// (KDEs, ellipsoid, metric) learn, is the object seed and the clicked object's own plane seeds
  /// (those holding >= other_seed_min_share of the object seed), so the first ellipsoid spans the
  /// whole object rather than the seed sphere's cap of it; the cut still decides every pixel. 0:
  /// the object seed alone (the thesis). Beyond the thesis; docs/seg.md, session 10.
  int own_seed_first_region = 1;
  /// > 0 (with other_seed_min_share > 0): a piece of the other objects' seeds (an 8-connected
  /// component of them inside the inner sphere) whose mean appearance + texture log-likelihood
  /// ratio (object minus background, the first models: the first region against the ring and the
  /// supporting plane's band) is below -this value looks like the clicked object, not like its
  /// surroundings: it is the clicked object's (a far piece of it split off by an object standing on
  /// it), free and in the first region, and the cut keeps its components holding such a piece
  /// (the far piece need not touch the seed's in the image). The ellipsoid does not vote (the first
  /// one spans the seed's side of the object only). 0 = off. Beyond the thesis; 6.5 chosen on the
  /// whole suite (6 to 7.5 give the same F1, 5 lets a neighbour in, 8.5 loses the gain;
  /// docs/seg.md, session 12).
  double other_seed_readmit_llr = 6.5;
  /// > 0 (with other_seed_min_share > 0): the clicked object's own plane seeds are cut to what
  /// lies under its top face, seen along the supporting plane's normal, when the click is on a
  /// horizontal top that the object seed holds whole and beyond which, through a narrower
  /// opening, lies another level top (two objects side by side, tops level, sharing one
  /// chapter-3 seed: touching-2's cans). The part beyond is another object's: hard background
  /// outside the object seed. The top face: the object seed's points within this distance of the
  /// seed point's height above the support. Gates: the face is open (level surface continues
  /// 2 cm beyond it) on at most own_seed_top_max_open of its outline, the seed point is at least
  /// own_seed_top_min_height_m above the support (a standing object under its top; a 2 cm book's
  /// long top fails the opening test otherwise), further fixed tests in OwnSeedsUnderTopFace. 0 =
  /// off. Beyond the thesis; 3 mm, 0.3 and 5.5 cm chosen on the whole suite (touching-2 objects 1
  /// and 2 0.77 / 0.52 -> 0.95 / 0.94, nothing else changes; docs/seg.md, session 12).
  double own_seed_top_band_m = 0.003;
  double own_seed_top_max_open = 0.3;
  double own_seed_top_min_height_m = 0.055;
  // --- distance metric learning, 4.4 ---
  DmlOptions dml;
  int dml_max_triplets = 2000;
  /// Share of the triplets whose similar pair is two background neighbours (the dissimilar point
  /// then from the object region); the rest pair object neighbours (4.4.1: similar pairs share a
  /// label, object or background).
  double dml_background_share = 0.0;
  // --- failure detection and recovery (beyond the thesis) ---
  /// Collapse (figure 4.11): the cut keeps less than this share of the object seed.
  double collapse_fraction = 0.5;
  /// Non-converging growth (figure 4.12): while still changing, more than this share of the
  /// region's outline touches the background ring ...
  double spill_fraction = 0.5;
  /// ... or at the iteration limit it grew by more than this factor over `growth_window`
  /// iterations.
  double growth_factor = 1.3;
  int growth_window = 2;
  // --- chapter-3 baseline ---
  /// The chapter-3 pipeline's parameters (params.yaml); its fallback cut uses its T, nu and
  /// models with the work window as the band.
  SegmentParams ch3;
  // --- Bjorkman-Kragic baseline ---
  int bk_iterations = 5;
  double bk_smoothness = 2.0;       ///< Potts weight scale, exp(-|colour diff|^2 / beta)
  double bk_plane_sigma_m = 0.004;  ///< dominant plane inlier noise (RANSAC threshold x 2)
  int bk_colour_bins = 8;           ///< colour histogram bins per channel

  /// False with a sentence in *error (may be null) when a value is out of range.
  bool IsValid(std::string* error) const;
};

/// Sets one scalar of OneClickOptions by its parameter-file key (oneclick_params.yaml): the member
/// names (`T`, `nu`, `max_iterations`, `object_seed_radius_m`, `bk_smoothness`, ...) and, for the
/// nested options, `ellipsoid_k_max`, `dml_mu`, `normals_triangles`, `features_median_ksize` and
/// the like (OneClickOptionsToKeyValues lists them all). `method` and `ch3` are not keys (the
/// method is chosen per call; ch3 comes from params.yaml). Checks the number's kind only (finite,
/// integral for int members); OneClickOptions::IsValid checks ranges. False with "one-click
/// options: <key>: <problem>" or "unknown key" in *error (may be null).
bool SetOneClickOption(OneClickOptions* options, const std::string& key, double value,
                       std::string* error);
/// Every key SetOneClickOption accepts with its value in `options`, in a fixed order.
std::vector<std::pair<std::string, double>> OneClickOptionsToKeyValues(
    const OneClickOptions& options);

/// Why the iteration stopped and what the failure handling did.
enum class OneClickOutcome {
  kConverged,          ///< labels stopped changing
  kIterationLimit,     ///< max_iterations reached while still changing
  kCollapseRecovered,  ///< collapsed; re-run with the object seed as a hard constraint succeeded
  kGrowthRecovered,    ///< grew without converging; rolled back to the last stable region
  kFailed              ///< collapsed and the recovery also produced nothing
};
const char* OneClickOutcomeName(OneClickOutcome outcome);

/// One iteration of models + metric -> graph cut -> regions.
struct OneClickIteration {
  int iteration = 0;         ///< 1-based
  int object_px = 0;         ///< object pixels after the cut
  int changed_px = 0;        ///< pixels whose label changed
  double energy = 0.0;       ///< eq. 4.1 of the cut
  double ellipsoid_k = 0.0;  ///< k of the accepted ellipsoid (0 = no ellipsoid)
  int dml_triplets = 0;
  int dml_violations = 0;  ///< triplets violating the margin after learning
  double dml_loss = 0.0;   ///< eq. 4.14 after learning
  std::string event;       ///< "", "collapse", "growth", "recovered" ...
  double seconds = 0.0;
};

struct OneClickResult {
  OneClickMethod method = OneClickMethod::kChapter4;
  cv::Mat mask;             ///< CV_8U image size, 255 = the object
  cv::Mat points_base;      ///< CV_32FC3 organized, base frame, NaN unknown (the whole image)
  cv::Point seed_px;        ///< the click
  cv::Point seed_depth_px;  ///< where the seed's depth came from (seed_px unless it had none)
  Eigen::Vector3d seed_point_base_m = Eigen::Vector3d::Zero();
  cv::Rect window;  ///< work window in the image
  int pixels = 0;   ///< object pixels
  int points = 0;   ///< object pixels with valid depth
  cv::Rect bbox_px;
  Eigen::Vector3d centroid_base_m = Eigen::Vector3d::Zero();
  OrientedBox box_base;  ///< PCA box of the object's points, base frame
  /// Learned matrices (chapter 4): index = JunctionType (convex, concave, undetermined), on the
  /// normalised rho of eq. 4.10; rho_scale are the normalisers (max of each feature).
  std::array<Eigen::Matrix4d, 3> metrics{};
  Eigen::Vector4d rho_scale = Eigen::Vector4d::Ones();
  Ellipsoid ellipsoid;  ///< last accepted ellipsoid (camera frame), valid = false if none
  /// The supporting plane ch4 kept out of the object (support_inlier_m > 0): n . p + d = 0 in
  /// the base frame with the seed on the positive side, as (n, d); zero when none was accepted.
  Eigen::Vector4d support_plane_base = Eigen::Vector4d::Zero();
  /// CV_32F window: -ln P(d | object) + ln P(d | background) of the last iteration's unaries
  /// (negative = object likelier; eq. 4.3 with the sign reversed). Chapter 4 only, else empty.
  cv::Mat unary_llr;
  std::vector<OneClickIteration> history;
  OneClickOutcome outcome = OneClickOutcome::kConverged;
  bool collapse_detected = false;
  bool growth_detected = false;
  std::string message;                                    ///< one sentence on what happened
  std::vector<std::pair<std::string, double>> timings_s;  ///< stage -> seconds
  double total_seconds = 0.0;
};

/// Segments the object seen at pixel (u, v) of `input` with `options.method`. See the header
/// comment for the contract. The seed's 3-D point is the median of the valid depth in its 5x5
/// window.
OneClickResult SegmentAtPixel(const SegmentInput& input, int u, int v,
                              const OneClickOptions& options);

}  // namespace armeye
