// ReconstructDepth: input checks, preparation, depth range, view selection, dispatch.
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "armeye/perception/depth.hpp"
#include "armeye/perception/depth_triangulation.hpp"
#include "depth_internal.hpp"

namespace armeye {

std::string ToString(DepthMethod method) {
  return method == DepthMethod::kThesis ? "thesis" : "fast";
}

bool ParseDepthMethod(const std::string& text, DepthMethod* method) {
  if (text == "fast") {
    *method = DepthMethod::kFast;
  } else if (text == "thesis") {
    *method = DepthMethod::kThesis;
  } else {
    return false;
  }
  return true;
}

bool DepthOptions::IsValid(std::string* error) const {
  std::ostringstream why;
  const bool range_auto = min_depth_m == 0.0 && max_depth_m == 0.0;
  if (!range_auto &&
      !(min_depth_m > 0.0 && max_depth_m > min_depth_m && std::isfinite(max_depth_m)))
    why << "depth range: need 0 < min_depth_m < max_depth_m (or both 0 for automatic), got "
        << min_depth_m << " and " << max_depth_m;
  else if (!(range_margin_near >= 1.0 && range_margin_near <= 10.0 && range_margin_far >= 1.0 &&
             range_margin_far <= 10.0))
    why << "range margins must be in [1, 10], got " << range_margin_near << " and "
        << range_margin_far;
  else if (max_planes < 8 || max_planes > 1024)
    why << "max_planes must be in [8, 1024], got " << max_planes;
  else if (!(max_sweep_evaluations >= 1e5))
    why << "max_sweep_evaluations must be >= 1e5, got " << max_sweep_evaluations;
  else if (max_pyramid_levels < 0 || max_pyramid_levels > 5)
    why << "max_pyramid_levels must be in [0, 5], got " << max_pyramid_levels;
  else if (max_views < 0)
    why << "max_views must be >= 0 (0 = all), got " << max_views;
  else if (!(best_view_fraction > 0.0 && best_view_fraction <= 1.0))
    why << "best_view_fraction must be in (0, 1], got " << best_view_fraction;
  else if (!(sgm_p1 >= 0.0 && sgm_p2 >= sgm_p1 && sgm_p2 <= 1000.0))
    why << "SGM penalties need 0 <= sgm_p1 <= sgm_p2 <= 1000, got " << sgm_p1 << " and " << sgm_p2;
  else if (!(depth_resolution_fraction >= 0.0 && depth_resolution_fraction < 1.0))
    why << "depth_resolution_fraction must be in [0, 1), got " << depth_resolution_fraction;
  else if (!(min_confidence >= 0.0 && min_confidence < 1.0))
    why << "min_confidence must be in [0, 1), got " << min_confidence;
  else if (max_hole_area_px < 0)
    why << "max_hole_area_px must be >= 0, got " << max_hole_area_px;
  else if (!(lr_max_diff_planes > 0.0))
    why << "lr_max_diff_planes must be positive, got " << lr_max_diff_planes;
  else if (tvl1_scales < 0 || tvl1_scales > 12)
    why << "tvl1_scales must be in [0, 12] (0 = automatic), got " << tvl1_scales;
  else if (median_radius_px < 0 || median_radius_px > 10)
    why << "median_radius_px must be in [0, 10], got " << median_radius_px;
  else if (!(min_ray_angle_deg > 0.0 && min_ray_angle_deg < 10.0))
    why << "min_ray_angle_deg must be in (0, 10), got " << min_ray_angle_deg;
  if (why.str().empty()) return true;
  if (error) *error = why.str();
  return false;
}

namespace depth_internal {

PreparedScan Prepare(const Scan& scan) {
  if (scan.frames.size() < 2)
    throw std::invalid_argument("depth: the scan has " + std::to_string(scan.frames.size()) +
                                " frame(s); depth from motion needs at least two");
  std::string why;
  if (!scan.IsValid(&why)) throw std::invalid_argument("depth: invalid scan: " + why);
  PreparedScan p;
  p.camera = scan.camera.Undistorted();
  p.reference = scan.reference;
  const Eigen::Isometry3d T_ref_base = scan.ref().T_base_camera.inverse();
  double widest = 0.0;
  for (const ScanFrame& f : scan.frames) {
    cv::Mat gray;
    if (f.image.channels() == 3) {
      cv::cvtColor(f.image, gray, cv::COLOR_BGR2GRAY);
    } else if (f.image.channels() == 4) {
      cv::cvtColor(f.image, gray, cv::COLOR_BGRA2GRAY);
    } else {
      gray = f.image;
    }
    if (gray.depth() != CV_8U) throw std::invalid_argument("depth: frame images must be 8-bit");
    p.gray.push_back(scan.camera.UndistortImage(gray));
    p.T_ref_frame.push_back(T_ref_base * f.T_base_camera);
    p.baseline_m.push_back(p.T_ref_frame.back().translation().norm());
    widest = std::max(widest, p.baseline_m.back());
  }
  if (!(widest >= 1e-3))
    throw std::invalid_argument(
        "depth: every frame's camera centre is within 1 mm of the reference's (identical poses "
        "give no parallax)");
  return p;
}

std::vector<int> SelectViews(const PreparedScan& p, int max_views) {
  std::vector<int> candidates;
  for (int j = 0; j < static_cast<int>(p.gray.size()); ++j)
    if (j != p.reference && p.baseline_m[static_cast<std::size_t>(j)] >= 1e-4)
      candidates.push_back(j);
  std::vector<int> chosen;
  std::vector<Eigen::Vector3d> centres = {Eigen::Vector3d::Zero()};
  const std::size_t want =
      max_views == 0 ? candidates.size() : std::min<std::size_t>(max_views, candidates.size());
  while (chosen.size() < want) {
    int best = -1;
    double best_d = -1.0;
    for (int j : candidates) {
      if (std::find(chosen.begin(), chosen.end(), j) != chosen.end()) continue;
      const Eigen::Vector3d c = p.T_ref_frame[static_cast<std::size_t>(j)].translation();
      double d = std::numeric_limits<double>::infinity();
      for (const auto& q : centres) d = std::min(d, (c - q).norm());
      if (d > best_d) {
        best_d = d;
        best = j;
      }
    }
    chosen.push_back(best);
    centres.push_back(p.T_ref_frame[static_cast<std::size_t>(best)].translation());
  }
  return chosen;
}

double DisparitySpanPx(const PreparedScan& p, int j, double rho_min, double rho_max) {
  const PinholeCamera& c = p.camera;
  const Eigen::Matrix3d K = c.KEigen();
  const Eigen::Isometry3d T_j_ref = p.T_ref_frame[static_cast<std::size_t>(j)].inverse();
  const Eigen::Matrix3d M = K * T_j_ref.linear() * K.inverse();
  const Eigen::Vector3d b = K * T_j_ref.translation();
  double span = 0.0;
  for (double u : {0.0, 0.5 * c.width, c.width - 1.0})
    for (double v : {0.0, 0.5 * c.height, c.height - 1.0}) {
      const Eigen::Vector3d a = M * Eigen::Vector3d(u, v, 1.0);
      const Eigen::Vector3d x0 = a + rho_min * b, x1 = a + rho_max * b;
      if (x0.z() <= 0 || x1.z() <= 0) continue;
      span = std::max(span, (x0.hnormalized() - x1.hnormalized()).norm());
    }
  return span;
}

bool EstimateDepthRange(const PreparedScan& p, double* min_depth_m, double* max_depth_m) {
  // Large images are tracked at 400-800 px width: the range needs a few hundred good points.
  int shrink = 0;
  while ((p.camera.width >> (shrink + 1)) >= 400) ++shrink;
  const double scale = 1.0 / (1 << shrink);
  auto down = [&](const cv::Mat& img) {
    cv::Mat d = img;
    for (int i = 0; i < shrink; ++i) cv::pyrDown(d, d);
    return d;
  };
  const cv::Mat ref = down(p.gray[static_cast<std::size_t>(p.reference)]);
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(ref, corners, 800, 0.005, 5);
  if (corners.size() < 10) return false;
  // A ladder of views by growing baseline, each at most kLadderRatio x the previous one, up to
  // the widest: the nearest view is tracked without a prior (small motion, no aliasing on
  // repetitive textures such as checkers), every wider one from the position predicted by the
  // depth triangulated so far, so a large motion never has to be found by the tracker's search.
  constexpr double kLadderRatio = 4.0;
  std::vector<int> views = SelectViews(p, 0);
  std::sort(views.begin(), views.end(), [&](int a, int b) {
    return p.baseline_m[static_cast<std::size_t>(a)] < p.baseline_m[static_cast<std::size_t>(b)];
  });
  std::vector<int> ladder;
  for (std::size_t i = 0; i < views.size(); ++i) {
    const double b = p.baseline_m[static_cast<std::size_t>(views[i])];
    if (b < 1e-3) continue;
    const bool last = i + 1 == views.size();
    const double next = last ? 0.0 : p.baseline_m[static_cast<std::size_t>(views[i + 1])];
    if (ladder.empty() || last ||
        next > kLadderRatio * p.baseline_m[static_cast<std::size_t>(ladder.back())])
      ladder.push_back(views[i]);
  }
  const PinholeCamera cam = p.camera.Scaled(scale);
  const Eigen::Matrix3d K = cam.KEigen(), K_inv = K.inverse();
  const std::size_t n = corners.size();
  std::vector<double> depth(n, 0.0);     // 0 = not triangulated yet
  std::vector<double> baseline(n, 0.0);  // of the view that gave depth[i]
  const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
  for (std::size_t stage = 0; stage < ladder.size(); ++stage) {
    const int j = ladder[stage];
    const Eigen::Isometry3d& T = p.T_ref_frame[static_cast<std::size_t>(j)];
    const Eigen::Isometry3d T_j_ref = T.inverse();
    // Predicted positions: from the depth so far, or for a point at infinity (the rotation alone).
    std::vector<cv::Point2f> fwd(n), back;
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d ray = K_inv * Eigen::Vector3d(corners[i].x, corners[i].y, 1.0);
      const Eigen::Vector3d q = depth[i] > 0.0 ? Eigen::Vector3d(K * (T_j_ref * (ray * depth[i])))
                                               : Eigen::Vector3d(K * (T_j_ref.linear() * ray));
      fwd[i] = q.z() > 1e-9 ? cv::Point2f(static_cast<float>(q.x() / q.z()),
                                          static_cast<float>(q.y() / q.z()))
                            : corners[i];
    }
    const std::vector<cv::Point2f> predicted = fwd;
    std::vector<uchar> st1, st2;
    std::vector<float> err;
    const cv::Mat other = down(p.gray[static_cast<std::size_t>(j)]);
    const int levels = stage == 0 ? 5 : 3;
    cv::calcOpticalFlowPyrLK(ref, other, corners, fwd, st1, err, cv::Size(21, 21), levels, term,
                             cv::OPTFLOW_USE_INITIAL_FLOW);
    back = corners;  // the backward track starts where the point came from
    cv::calcOpticalFlowPyrLK(other, ref, fwd, back, st2, err, cv::Size(21, 21), levels, term,
                             cv::OPTFLOW_USE_INITIAL_FLOW);
    for (std::size_t i = 0; i < n; ++i) {
      if (!st1[i] || !st2[i] || cv::norm(back[i] - corners[i]) > 0.5) continue;
      // A tracked point far from where its depth put it jumped to another repetition of the
      // texture (or is an occlusion): keep the earlier estimate.
      if (depth[i] > 0.0 && cv::norm(fwd[i] - predicted[i]) > 3.0) continue;
      const Eigen::Vector3d v = K_inv * Eigen::Vector3d(corners[i].x, corners[i].y, 1.0);
      const Eigen::Vector3d vp = T.linear() * (K_inv * Eigen::Vector3d(fwd[i].x, fwd[i].y, 1.0));
      const auto pt = TriangulateClosestApproach(v, vp, T.translation(), 0.2 * M_PI / 180.0);
      if (pt && pt->z() > 0.0) {
        depth[i] = pt->z();
        baseline[i] = p.baseline_m[static_cast<std::size_t>(j)];
      }
    }
  }
  // The range comes from points confirmed by a wide view (at least half the widest baseline):
  // a depth from the nearest views alone is too uncertain to widen the range for.
  const double widest =
      ladder.empty() ? 0.0 : p.baseline_m[static_cast<std::size_t>(ladder.back())];
  std::vector<double> depths;
  for (std::size_t i = 0; i < n; ++i)
    if (depth[i] > 0.0 && baseline[i] >= 0.5 * widest) depths.push_back(depth[i]);
  if (depths.size() < 10)  // the wide views see too little: take what the nearer ones give
    for (std::size_t i = 0; i < n; ++i)
      if (depth[i] > 0.0 && baseline[i] < 0.5 * widest) depths.push_back(depth[i]);
  if (depths.size() < 10) return false;
  std::sort(depths.begin(), depths.end());
  *min_depth_m = depths[static_cast<std::size_t>(0.04 * (depths.size() - 1))];
  *max_depth_m = depths[static_cast<std::size_t>(0.96 * (depths.size() - 1))];
  return *max_depth_m > *min_depth_m;
}

void ResolveDepthRange(const PreparedScan& p, const DepthOptions& o, double* lo, double* hi) {
  if (o.min_depth_m > 0.0) {
    *lo = o.min_depth_m;
    *hi = o.max_depth_m;
    return;
  }
  if (EstimateDepthRange(p, lo, hi)) {
    // Widen in inverse depth: rho in [rho_min / margin, rho_max * margin].
    *hi *= o.range_margin_far;
    *lo /= o.range_margin_near;
  } else {
    *lo = 0.2;
    *hi = 20.0;
  }
}

}  // namespace depth_internal

DepthResult ReconstructDepth(const Scan& scan, const DepthOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("depth options: " + why);
  const auto t0 = std::chrono::steady_clock::now();
  DepthResult r;
  r.method = options.method;
  depth_internal::StageTimer timer(&r.timings);
  const depth_internal::PreparedScan p = depth_internal::Prepare(scan);
  timer.Mark("prepare");
  if (options.method == DepthMethod::kThesis) {
    depth_internal::ReconstructThesis(p, options, &r);
  } else {
    depth_internal::ReconstructFast(p, options, &r);
  }
  timer.Restart();
  r.camera = p.camera;
  r.points_base = DepthToPointsBase(r.depth_m, p.camera, scan.ref().T_base_camera);
  timer.Mark("points");
  r.valid_fraction = r.depth_m.empty() ? 0.0
                                       : static_cast<double>(cv::countNonZero(r.depth_m > 0.0f)) /
                                             static_cast<double>(r.depth_m.total());
  r.total_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace armeye
