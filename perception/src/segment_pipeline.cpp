#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include "param_table.hpp"
#include "segment_internal.hpp"

namespace armeye {
namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

using param_detail::ParamRef;

std::vector<ParamRef> Refs(SegmentParams& p) {
  return {
      {"T", &p.T, nullptr, nullptr},
      {"nu", &p.nu, nullptr, nullptr},
      {"median_ksize", nullptr, &p.features.median_ksize, nullptr},
      {"color_space", nullptr, reinterpret_cast<int*>(&p.features.color), nullptr},
      {"texture_smooth_sigma_px", &p.features.texture_smooth_sigma_px, nullptr, nullptr},
      {"patch_norm_sigma_px", &p.features.patch_norm_sigma_px, nullptr, nullptr},
      {"curvature_half_window_px", nullptr, &p.features.curvature_half_window_px, nullptr},
      {"curvature_min_points", nullptr, &p.features.curvature_min_points, nullptr},
      {"histogram_bins", nullptr, &p.histogram_bins, nullptr},
      {"histogram_prior", &p.histogram_prior, nullptr, nullptr},
      {"texture_dims", nullptr, &p.texture_dims, nullptr},
      {"texture_components", nullptr, &p.texture_components, nullptr},
      {"curvature_components", nullptr, &p.curvature_components, nullptr},
      {"gmm_max_samples", nullptr, &p.gmm_max_samples, nullptr},
      {"gmm_iterations", nullptr, &p.gmm_iterations, nullptr},
      {"background_window_px", nullptr, &p.background_window_px, nullptr},
      {"boundary_dilate_px", &p.boundary_dilate_px, nullptr, nullptr},
      {"band_px", &p.band_px, nullptr, nullptr},
      {"min_seed_px", nullptr, &p.min_seed_px, nullptr},
      {"max_seed_fraction", &p.max_seed_fraction, nullptr, nullptr},
      {"min_depth_gradient", &p.min_depth_gradient, nullptr, nullptr},
      {"min_neg_curvature", &p.min_neg_curvature, nullptr, nullptr},
      {"seed_erode_px", &p.seed_erode_px, nullptr, nullptr},
      {"min_boundary_px", nullptr, &p.min_boundary_px, nullptr},
      {"depth_median_ksize", nullptr, &p.depth_median_ksize, nullptr},
      {"texture_offset_px", nullptr, &p.texture_offset_px, nullptr},
      {"seed_method", nullptr, reinterpret_cast<int*>(&p.seed_method), nullptr},
      {"plane_iterations", nullptr, &p.plane_iterations, nullptr},
      {"plane_sample_step_px", nullptr, &p.plane_sample_step_px, nullptr},
      {"plane_inlier_m", &p.plane_inlier_m, nullptr, nullptr},
      {"plane_height_sigmas", &p.plane_height_sigmas, nullptr, nullptr},
      {"plane_min_height_m", &p.plane_min_height_m, nullptr, nullptr},
      {"plane_max_height_m", &p.plane_max_height_m, nullptr, nullptr},
      {"plane_support_min_area_m2", &p.plane_support_min_area_m2, nullptr, nullptr},
      {"plane_max_planes", nullptr, &p.plane_max_planes, nullptr},
      {"plane_split_dilate_px", &p.plane_split_dilate_px, nullptr, nullptr},
      {"plane_background_gap_px", &p.plane_background_gap_px, nullptr, nullptr},
      {"plane_background_low_height_m", &p.plane_background_low_height_m, nullptr, nullptr},
      {"plane_background_low_reach_px", &p.plane_background_low_reach_px, nullptr, nullptr},
      {"seed_min_confidence", &p.seed_min_confidence, nullptr, nullptr},
      {"plane_neck_ratio", &p.plane_neck_ratio, nullptr, nullptr},
      {"min_object_px", nullptr, &p.min_object_px, nullptr},
      {"plane_merge_max_edge_fraction", &p.plane_merge_max_edge_fraction, nullptr, nullptr},
      {"plane_merge_gap_px", &p.plane_merge_gap_px, nullptr, nullptr},
      {"plane_merge_rim_max_edge_fraction", &p.plane_merge_rim_max_edge_fraction, nullptr, nullptr},
      {"plane_merge_rim_min_curvature", &p.plane_merge_rim_min_curvature, nullptr, nullptr},
      {"plane_merge_min_bend", &p.plane_merge_min_bend, nullptr, nullptr},
      {"plane_merge_rim_min_bend", &p.plane_merge_rim_min_bend, nullptr, nullptr},
      {"plane_merge_float_m", &p.plane_merge_float_m, nullptr, nullptr},
      {"plane_merge_front_ring_fraction", &p.plane_merge_front_ring_fraction, nullptr, nullptr},
      {"plane_merge_front_min_share", &p.plane_merge_front_min_share, nullptr, nullptr},
      {"plane_merge_front_max_rise_m", &p.plane_merge_front_max_rise_m, nullptr, nullptr},
      {"plane_plateau_cell_m", &p.plane_plateau_cell_m, nullptr, nullptr},
      {"plane_plateau_min_area_m2", &p.plane_plateau_min_area_m2, nullptr, nullptr},
      {"plane_plateau_min_step_m", &p.plane_plateau_min_step_m, nullptr, nullptr},
      {"plane_neck_min_core_px", nullptr, &p.plane_neck_min_core_px, nullptr},
      {"keep_seed_component", nullptr, nullptr, &p.keep_seed_component},
      {"pairwise_depth", nullptr, nullptr, &p.pairwise_depth},
      {"pairwise_curvature", nullptr, nullptr, &p.pairwise_curvature},
  };
}

// Holes of an object's cut (4-connected components of non-object pixels inside the roi, not
// reaching its border) whose every pixel is a free (hard 0) candidate above the support plane:
// appearance alone carved them (a face coloured like the table), geometry says they stand on the
// object; they join it. Holes smaller than `any_below_px` join it whatever they hold (speckled
// depth inside a face leaves non-candidate pinholes; a region that small would be dropped as a
// speck anyway, see min_object_px); pixels of another seed among them stay that seed's when the
// overlaps are resolved. Larger holes showing the table (a handle's opening) or holding another
// seed stay.
void FillCandidateHoles(const cv::Mat& candidates_roi, const cv::Mat& hard, int any_below_px,
                        cv::Mat* mask) {
  cv::Mat cc, st, ce;
  const int nc = cv::connectedComponentsWithStats(*mask == 0, cc, st, ce, 4, CV_32S);
  std::vector<std::uint8_t> keep_out(static_cast<std::size_t>(nc), 0);
  const int w = mask->cols, h = mask->rows;
  for (int y = 0; y < h; ++y) {
    const int* c = cc.ptr<int>(y);
    const std::uint8_t* cand = candidates_roi.ptr<std::uint8_t>(y);
    const std::uint8_t* hd = hard.ptr<std::uint8_t>(y);
    for (int x = 0; x < w; ++x) {
      if (!c[x]) continue;
      const bool border = x == 0 || y == 0 || x == w - 1 || y == h - 1;
      const bool small = st.at<int>(c[x], cv::CC_STAT_AREA) < any_below_px;
      if (border || (!small && (!cand[x] || hd[x] != 0))) {
        keep_out[static_cast<std::size_t>(c[x])] = 1;
      }
    }
  }
  for (int y = 0; y < h; ++y) {
    const int* c = cc.ptr<int>(y);
    std::uint8_t* m = mask->ptr<std::uint8_t>(y);
    for (int x = 0; x < w; ++x) {
      if (c[x] && !keep_out[static_cast<std::size_t>(c[x])]) m[x] = 255;
    }
  }
}

}  // namespace

bool SegmentParams::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = "segment params: " + m;
    return false;
  };
  if (!(T > 0) || !std::isfinite(T)) return fail("T must be positive");
  if (!(nu > 0) || !std::isfinite(nu)) return fail("nu must be positive");
  if (!features.IsValid(error)) return false;
  if (histogram_bins < 2 || histogram_bins > 64) return fail("histogram_bins must be in [2, 64]");
  if (!(histogram_prior > 0)) return fail("histogram_prior must be positive");
  if (texture_dims < 1 || texture_dims > 4 || texture_dims > features.BankSize()) {
    return fail("texture_dims must be in [1, 4]");
  }
  if (texture_components < 1 || texture_components > 16 || curvature_components < 1 ||
      curvature_components > 16) {
    return fail("GMM components must be in [1, 16]");
  }
  if (gmm_max_samples < 50 || gmm_iterations < 0) return fail("gmm_max_samples must be >= 50");
  if (background_window_px < 0) return fail("background_window_px must be >= 0");
  if (!(boundary_dilate_px >= 0) || !(band_px >= 1) || !(seed_erode_px >= 0)) {
    return fail("boundary_dilate_px, seed_erode_px must be >= 0 and band_px >= 1");
  }
  if (min_seed_px < 1) return fail("min_seed_px must be >= 1");
  if (!(max_seed_fraction > 0 && max_seed_fraction <= 1)) {
    return fail("max_seed_fraction must be in (0, 1]");
  }
  if (!(min_depth_gradient >= 0) || !(min_neg_curvature >= 0)) {
    return fail("threshold floors must be >= 0");
  }
  if (texture_offset_px < 0) return fail("texture_offset_px must be >= 0");
  if (min_boundary_px < 0) return fail("min_boundary_px must be >= 0");
  if (depth_median_ksize != 1 && depth_median_ksize != 3 && depth_median_ksize != 5) {
    return fail("depth_median_ksize must be 1, 3 or 5");
  }
  if (seed_method != SeedMethod::kContours && seed_method != SeedMethod::kPlane) {
    return fail("seed_method must be 0 (contours, thesis 3.3) or 1 (plane)");
  }
  if (plane_iterations < 1 || plane_iterations > 100000) {
    return fail("plane_iterations must be in [1, 100000]");
  }
  if (plane_sample_step_px < 1 || plane_sample_step_px > 64) {
    return fail("plane_sample_step_px must be in [1, 64]");
  }
  if (!(plane_inlier_m > 0) || !(plane_height_sigmas >= 0) || !(plane_min_height_m >= 0) ||
      !std::isfinite(plane_inlier_m) || !std::isfinite(plane_height_sigmas) ||
      !std::isfinite(plane_min_height_m)) {
    return fail("plane_inlier_m must be positive, plane_height_sigmas and plane_min_height_m >= 0");
  }
  if (!(plane_max_height_m > plane_min_height_m)) {
    return fail("plane_max_height_m must exceed plane_min_height_m");
  }
  if (!(plane_support_min_area_m2 >= 0) || !std::isfinite(plane_support_min_area_m2)) {
    return fail("plane_support_min_area_m2 must be >= 0");
  }
  if (plane_max_planes < 1 || plane_max_planes > 8)
    return fail("plane_max_planes must be in [1, 8]");
  if (!(plane_neck_ratio >= 0) || !std::isfinite(plane_neck_ratio)) {
    return fail("plane_neck_ratio must be >= 0");
  }
  if (min_object_px < 0) return fail("min_object_px must be >= 0");
  if (!(plane_merge_max_edge_fraction >= 0 && plane_merge_max_edge_fraction <= 1)) {
    return fail("plane_merge_max_edge_fraction must be in [0, 1]");
  }
  if (!(plane_merge_rim_max_edge_fraction >= 0 && plane_merge_rim_max_edge_fraction <= 1) ||
      !std::isfinite(plane_merge_rim_min_curvature) || !std::isfinite(plane_merge_rim_min_bend) ||
      !std::isfinite(plane_merge_min_bend)) {
    return fail(
        "plane_merge_rim_max_edge_fraction must be in [0, 1], the rim curvature and bends finite");
  }
  if (!(plane_merge_float_m >= 0 && plane_merge_float_m <= 1) ||
      !(plane_merge_front_ring_fraction >= 0 && plane_merge_front_ring_fraction <= 1) ||
      !(plane_merge_front_min_share >= 0 && plane_merge_front_min_share <= 1) ||
      !std::isfinite(plane_merge_front_max_rise_m)) {
    return fail(
        "plane_merge_float_m must be in [0, 1] m, plane_merge_front_ring_fraction and "
        "plane_merge_front_min_share in [0, 1], plane_merge_front_max_rise_m finite");
  }
  if (!(plane_plateau_cell_m >= 0 && plane_plateau_cell_m <= 0.1) ||
      !(plane_plateau_min_area_m2 >= 0 && plane_plateau_min_area_m2 <= 1) ||
      !(plane_plateau_min_step_m > 0 && plane_plateau_min_step_m <= 1)) {
    return fail(
        "plane_plateau_cell_m must be in [0, 0.1] m, plane_plateau_min_area_m2 in [0, 1] m^2 and "
        "plane_plateau_min_step_m in (0, 1] m");
  }
  if (!(plane_merge_gap_px >= 1 && plane_merge_gap_px <= 50)) {
    return fail("plane_merge_gap_px must be in [1, 50]");
  }
  if (plane_neck_min_core_px < 1) return fail("plane_neck_min_core_px must be >= 1");
  if (!(seed_min_confidence >= 0 && seed_min_confidence <= 1)) {
    return fail("seed_min_confidence must be in [0, 1]");
  }
  if (!(plane_background_low_height_m >= 0 && plane_background_low_height_m <= 1) ||
      !(plane_background_low_reach_px >= 0 && plane_background_low_reach_px <= 1000)) {
    return fail(
        "plane_background_low_height_m must be in [0, 1] m and plane_background_low_reach_px in "
        "[0, 1000]");
  }
  if (!std::isfinite(plane_split_dilate_px) || !std::isfinite(plane_background_gap_px) ||
      plane_split_dilate_px > 50 || plane_background_gap_px > 1000) {
    return fail("plane_split_dilate_px must be <= 50 and plane_background_gap_px <= 1000 px");
  }
  return true;
}

bool SetSegmentParam(SegmentParams* params, const std::string& key, double value,
                     std::string* error) {
  // The enums are ints in the table: their ranges are checked before the cast.
  const bool integral = value == std::floor(value);
  if (key == "color_space" && integral && (value < 0 || value > 2)) {
    if (error) *error = "segment params: color_space: 0 = Lab, 1 = HSV, 2 = gray";
    return false;
  }
  if (key == "seed_method" && integral && (value < 0 || value > 1)) {
    if (error) *error = "segment params: seed_method: 0 = contours (thesis 3.3), 1 = plane";
    return false;
  }
  return param_detail::SetParam(Refs(*params), "segment params", key, value, error);
}

std::vector<std::pair<std::string, double>> SegmentParamsToKeyValues(const SegmentParams& params) {
  SegmentParams copy = params;
  return param_detail::KeyValues(Refs(copy));
}

namespace segment_detail {

void ComputeBaseFeatures(const SegmentInput& in, const SegmentParams& params, SceneFeatures* f,
                         std::vector<std::pair<std::string, double>>* timings,
                         const cv::Mat& curvature_mask) {
  std::string error;
  if (!params.IsValid(&error)) throw std::invalid_argument(error);
  if (!in.camera.IsValid(&error)) throw std::invalid_argument("segment: camera: " + error);
  const cv::Size size = in.camera.size();
  if (in.image.size() != size || in.image.depth() != CV_8U ||
      (in.image.channels() != 1 && in.image.channels() != 3)) {
    throw std::invalid_argument("segment: image must be 8-bit gray or BGR of the camera size");
  }
  if (in.depth_m.size() != size || in.depth_m.type() != CV_32F) {
    throw std::invalid_argument("segment: depth must be CV_32F metres of the camera size");
  }
  if (!in.confidence.empty() && (in.confidence.size() != size || in.confidence.type() != CV_32F)) {
    throw std::invalid_argument(
        "segment: confidence must be empty or CV_32F (0..1) of the camera size");
  }
  auto t0 = Clock::now();
  f->depth_m = in.depth_m;
  // Depth for the geometric features (gradient, curvature). The smoothed map is a new buffer: a
  // header of in.depth_m as medianBlur's destination would be reused (same size and type) and
  // overwrite the caller's depth.
  cv::Mat depth_geo = in.depth_m;
  if (params.depth_median_ksize > 1) {
    cv::Mat filled = in.depth_m.clone();
    cv::patchNaNs(filled, 0.0);
    depth_geo = cv::Mat();
    cv::medianBlur(filled, depth_geo, params.depth_median_ksize);
    depth_geo.setTo(std::numeric_limits<float>::quiet_NaN(), filled <= 0);
  }
  f->depth_smoothed_m = depth_geo;
  f->appearance = ComputeAppearance(in.image, params.features);
  if (timings) timings->emplace_back("appearance", Since(t0));
  t0 = Clock::now();
  f->curvature = ComputeCurvature(depth_geo, in.camera, params.features, &f->curvature_valid,
                                  &f->normals, curvature_mask);
  if (timings) timings->emplace_back("curvature", Since(t0));
  t0 = Clock::now();
  f->depth_gradient = DepthGradientMagnitude(depth_geo, 1.0f);
  f->points_base = DepthToPointsBase(in.depth_m, in.camera, in.T_base_camera);
  if (timings) timings->emplace_back("depth_gradient_points", Since(t0));
}

void ComputeTextureFeature(const cv::Mat& image, const SegmentParams& params,
                           const cv::Mat& sample_mask, SceneFeatures* f,
                           std::vector<std::pair<std::string, double>>* timings, int downsample,
                           int pca_samples) {
  const auto t0 = Clock::now();
  // Texture on a half-resolution grid (the responses are smoothed far beyond a pixel anyway),
  // projected on the leading components of the samples, then brought to full size.
  const cv::Size size = image.size();
  const int ds = std::max(1, downsample);
  const cv::Size half((size.width + ds - 1) / ds, (size.height + ds - 1) / ds);
  const std::vector<cv::Mat> bank = ComputeTextureBank(image, params.features, half);
  cv::Mat mask_half;
  if (sample_mask.empty()) {
    mask_half = cv::Mat(half, CV_8U, cv::Scalar(255));
  } else {
    cv::resize(sample_mask, mask_half, half, 0, 0, cv::INTER_NEAREST);
  }
  if (cv::countNonZero(mask_half) < params.texture_dims + 1) mask_half.setTo(255);
  const cv::Mat tex_half = ProjectTexture(bank, mask_half, params.texture_dims, pca_samples);
  cv::resize(tex_half, f->texture, size, 0, 0, cv::INTER_LINEAR);
  if (timings) timings->emplace_back("texture", Since(t0));
}

cv::Mat ValidDepthMask(const cv::Mat& depth_m) {
  cv::Mat valid(depth_m.size(), CV_8U);
  for (int y = 0; y < depth_m.rows; ++y) {
    const float* d = depth_m.ptr<float>(y);
    std::uint8_t* m = valid.ptr<std::uint8_t>(y);
    for (int x = 0; x < depth_m.cols; ++x) m[x] = IsValidDepth(d[x]) ? 255 : 0;
  }
  return valid;
}

}  // namespace segment_detail

ScenePreparation PrepareScene(const SegmentInput& in, const SegmentParams& params) {
  ScenePreparation s;
  SceneFeatures& f = s.features;
  segment_detail::ComputeBaseFeatures(in, params, &f, &s.timings_s);
  auto t0 = Clock::now();
  const cv::Mat valid = segment_detail::ValidDepthMask(in.depth_m);
  s.seeds = params.seed_method == SeedMethod::kPlane
                ? DetectSeedsOnPlane(f.depth_smoothed_m, in.camera, f.depth_gradient, f.curvature,
                                     valid, params, in.confidence)
                : DetectSeeds(f.depth_gradient, f.curvature, valid, params);
  s.timings_s.emplace_back("seeds", Since(t0));
  segment_detail::ComputeTextureFeature(in.image, params, s.seeds.seeds != 0, &f, &s.timings_s);
  t0 = Clock::now();
  for (int id = 1; id <= s.seeds.objects; ++id) {
    s.objects.push_back(segment_detail::BuildObjectProblem(f, s.seeds, id, params));
  }
  s.timings_s.emplace_back("models_and_edges", Since(t0));
  return s;
}

OrientedBox segment_detail::PcaBox(const std::vector<Eigen::Vector3d>& pts) {
  OrientedBox box;
  if (pts.size() < 3) {
    if (!pts.empty()) box.center_m = pts[0];
    return box;
  }
  Eigen::Vector3d mean;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(Scatter(pts, &mean));
  Eigen::Matrix3d axes;
  axes.row(0) = es.eigenvectors().col(2).transpose();
  axes.row(1) = es.eigenvectors().col(1).transpose();
  axes.row(2) = axes.row(0).cross(axes.row(1)).normalized();
  // Extents from the 1st to the 99th percentile along each axis (depth speckle at the rim
  // would otherwise set the box).
  Eigen::Vector3d lo, hi;
  std::vector<double> proj(pts.size());
  for (int a = 0; a < 3; ++a) {
    for (std::size_t i = 0; i < pts.size(); ++i) proj[i] = axes.row(a).dot(pts[i] - mean);
    const std::size_t k1 = pts.size() / 100, k99 = pts.size() - 1 - pts.size() / 100;
    std::nth_element(proj.begin(), proj.begin() + static_cast<std::ptrdiff_t>(k1), proj.end());
    lo[a] = proj[k1];
    std::nth_element(proj.begin(), proj.begin() + static_cast<std::ptrdiff_t>(k99), proj.end());
    hi[a] = proj[k99];
  }
  box.axes = axes;
  box.size_m = hi - lo;
  box.center_m = mean + axes.transpose() * ((lo + hi) * 0.5);
  return box;
}

SegmentResult Segment(const SegmentInput& input, const SegmentParams& params) {
  const auto t_all = Clock::now();
  ScenePreparation prep = PrepareScene(input, params);
  SegmentResult r;
  r.timings_s = prep.timings_s;
  auto t0 = Clock::now();
  const cv::Size size = input.camera.size();
  cv::Mat owner(size, CV_16U, cv::Scalar(0));
  cv::Mat score(size, CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
  GridMaxFlow<float> solver;
  std::vector<double> energies;
  for (const ObjectProblem& p : prep.objects) {
    cv::Mat mask = CutObject(p, params.T, params.nu, &solver);
    energies.push_back(p.Energy(mask, params.T, params.nu));
    if (params.keep_seed_component) {
      cv::Mat cc;
      const int n = cv::connectedComponents(mask, cc, 8, CV_32S);
      std::vector<std::uint8_t> keep(static_cast<std::size_t>(n), 0);
      for (int y = 0; y < mask.rows; ++y) {
        for (int x = 0; x < mask.cols; ++x) {
          if (p.hard.at<std::uint8_t>(y, x) == 1)
            keep[static_cast<std::size_t>(cc.at<int>(y, x))] = 1;
        }
      }
      for (int y = 0; y < mask.rows; ++y) {
        for (int x = 0; x < mask.cols; ++x) {
          if (!keep[static_cast<std::size_t>(cc.at<int>(y, x))]) mask.at<std::uint8_t>(y, x) = 0;
        }
      }
    }
    if (!prep.seeds.candidates.empty())
      FillCandidateHoles(prep.seeds.candidates(p.roi), p.hard, params.min_object_px, &mask);
    // Overlaps between objects: the pixel goes to the object whose models explain it best.
    for (int y = 0; y < mask.rows; ++y) {
      for (int x = 0; x < mask.cols; ++x) {
        if (!mask.at<std::uint8_t>(y, x)) continue;
        const float llr = p.hard.at<std::uint8_t>(y, x) == 1
                              ? -std::numeric_limits<float>::infinity()
                              : p.cost_object.at<float>(y, x) - p.cost_background.at<float>(y, x);
        float& best = score.at<float>(y + p.roi.y, x + p.roi.x);
        if (llr < best || owner.at<std::uint16_t>(y + p.roi.y, x + p.roi.x) == 0) {
          best = llr;
          owner.at<std::uint16_t>(y + p.roi.y, x + p.roi.x) = static_cast<std::uint16_t>(p.seed_id);
        }
      }
    }
  }
  r.timings_s.emplace_back("cuts", Since(t0));
  t0 = Clock::now();
  // Objects 1..N in seed order (seeds that lost every pixel are dropped).
  const int n_seeds = prep.seeds.objects;
  std::vector<int> count(static_cast<std::size_t>(n_seeds + 1), 0);
  for (int y = 0; y < size.height; ++y) {
    for (int x = 0; x < size.width; ++x) ++count[owner.at<std::uint16_t>(y, x)];
  }
  std::vector<std::uint16_t> remap(static_cast<std::size_t>(n_seeds + 1), 0);
  std::vector<int> seed_of;
  for (int s = 1; s <= n_seeds; ++s) {
    if (count[static_cast<std::size_t>(s)] > 0 &&
        count[static_cast<std::size_t>(s)] >= params.min_object_px) {
      seed_of.push_back(s);
      remap[static_cast<std::size_t>(s)] = static_cast<std::uint16_t>(seed_of.size());
    }
  }
  r.labels = cv::Mat(size, CV_16U, cv::Scalar(0));
  std::vector<std::vector<Eigen::Vector3d>> pts(seed_of.size() + 1);
  std::vector<cv::Rect> boxes(seed_of.size() + 1);
  std::vector<int> pixels(seed_of.size() + 1, 0);
  for (int y = 0; y < size.height; ++y) {
    for (int x = 0; x < size.width; ++x) {
      const std::uint16_t id = remap[owner.at<std::uint16_t>(y, x)];
      if (!id) continue;
      r.labels.at<std::uint16_t>(y, x) = id;
      boxes[id] = pixels[id] ? (boxes[id] | cv::Rect(x, y, 1, 1)) : cv::Rect(x, y, 1, 1);
      ++pixels[id];
      const cv::Vec3f p = prep.features.points_base.at<cv::Vec3f>(y, x);
      if (std::isfinite(p[0])) pts[id].emplace_back(p[0], p[1], p[2]);
    }
  }
  for (std::size_t i = 0; i < seed_of.size(); ++i) {
    const int id = static_cast<int>(i + 1);
    SegmentedObject o;
    o.id = id;
    o.pixels = pixels[static_cast<std::size_t>(id)];
    o.seed_pixels = cv::countNonZero(prep.seeds.seeds == seed_of[i]);
    o.bbox_px = boxes[static_cast<std::size_t>(id)];
    o.points = static_cast<int>(pts[static_cast<std::size_t>(id)].size());
    if (o.points > 0) {
      Eigen::Vector3d m = Eigen::Vector3d::Zero();
      for (const auto& p : pts[static_cast<std::size_t>(id)]) m += p;
      o.centroid_base_m = m / o.points;
    }
    o.box_base = segment_detail::PcaBox(pts[static_cast<std::size_t>(id)]);
    o.energy = energies[static_cast<std::size_t>(seed_of[i] - 1)];
    r.objects.push_back(o);
  }
  r.seeds = std::move(prep.seeds);
  r.points_base = prep.features.points_base;
  r.timings_s.emplace_back("objects", Since(t0));
  r.total_seconds = Since(t_all);
  return r;
}

}  // namespace armeye
