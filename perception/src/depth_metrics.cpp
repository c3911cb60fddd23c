#include "armeye/perception/depth_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>
#include <stdexcept>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

namespace armeye {
namespace {

bool Valid(float z) {
  return std::isfinite(z) && z > 0.0f;
}

/// Least-squares plane (unit normal n, offset d: n.p + d = 0) of points.
bool FitPlane(const std::vector<Eigen::Vector3d>& pts, Eigen::Vector3d* n, double* d) {
  if (pts.size() < 3) return false;
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : pts) c += p;
  c /= static_cast<double>(pts.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& p : pts) cov += (p - c) * (p - c).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  *n = es.eigenvectors().col(0);
  *d = -n->dot(c);
  return true;
}

/// RMS distance of points from the plane n.p + d = 0 (non-empty points).
double RmsToPlane(const std::vector<Eigen::Vector3d>& pts, const Eigen::Vector3d& n, double d) {
  double se = 0.0;
  for (const auto& p : pts) se += std::pow(n.dot(p) + d, 2);
  return std::sqrt(se / static_cast<double>(pts.size()));
}

/// RANSAC plane on points with a per-point tolerance; returns the inlier flags of the best.
std::vector<char> RansacPlane(const std::vector<Eigen::Vector3d>& pts,
                              const std::vector<double>& tol, std::mt19937* rng) {
  std::vector<char> best(pts.size(), 0);
  if (pts.size() < 3) return best;
  std::uniform_int_distribution<std::size_t> pick(0, pts.size() - 1);
  std::size_t best_count = 0;
  for (int it = 0; it < 300; ++it) {
    const auto& a = pts[pick(*rng)];
    const auto& b = pts[pick(*rng)];
    const auto& c = pts[pick(*rng)];
    Eigen::Vector3d n = (b - a).cross(c - a);
    if (n.norm() < 1e-12) continue;
    n.normalize();
    const double d = -n.dot(a);
    std::size_t count = 0;
    for (std::size_t i = 0; i < pts.size(); i += 7) count += std::abs(n.dot(pts[i]) + d) <= tol[i];
    if (count > best_count) {
      best_count = count;
      for (std::size_t i = 0; i < pts.size(); ++i) best[i] = std::abs(n.dot(pts[i]) + d) <= tol[i];
    }
  }
  // Refine once by least squares on the inliers.
  std::vector<Eigen::Vector3d> in;
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (best[i]) in.push_back(pts[i]);
  Eigen::Vector3d n;
  double d;
  if (FitPlane(in, &n, &d))
    for (std::size_t i = 0; i < pts.size(); ++i) best[i] = std::abs(n.dot(pts[i]) + d) <= tol[i];
  return best;
}

}  // namespace

bool DepthEvalOptions::IsValid(std::string* error) const {
  std::ostringstream why;
  if (!(fx_baseline_px_m >= 0.0))
    why << "fx_baseline_px_m must be >= 0";
  else if (!(bad_threshold_px > 0.0))
    why << "bad_threshold_px must be positive";
  else if (plane_interior_margin_px < 0)
    why << "plane_interior_margin_px must be >= 0";
  else if (max_planes < 0)
    why << "max_planes must be >= 0";
  else if (!(min_plane_fraction > 0.0 && min_plane_fraction <= 1.0))
    why << "min_plane_fraction must be in (0, 1]";
  else if (!(plane_tolerance_m > 0.0) || !(plane_tolerance_rel >= 0.0))
    why << "plane tolerances must be positive";
  if (why.str().empty()) return true;
  if (error) *error = why.str();
  return false;
}

DepthMetrics EvaluateDepth(const cv::Mat& depth_m, const cv::Mat& gt_depth_m,
                           const PinholeCamera& camera, const DepthEvalOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw std::invalid_argument("depth evaluation options: " + why);
  if (depth_m.size() != gt_depth_m.size() || depth_m.type() != CV_32F ||
      gt_depth_m.type() != CV_32F)
    throw std::invalid_argument(
        "depth evaluation: the estimate and the ground truth must be CV_32F maps of the same size");
  DepthMetrics m;
  double abs_rel = 0.0, sq = 0.0;
  int within = 0, bad = 0;
  for (int y = 0; y < gt_depth_m.rows; ++y) {
    const float* g = gt_depth_m.ptr<float>(y);
    const float* e = depth_m.ptr<float>(y);
    for (int x = 0; x < gt_depth_m.cols; ++x) {
      if (!Valid(g[x])) continue;
      ++m.gt_pixels;
      if (!Valid(e[x])) {
        ++bad;
        continue;
      }
      ++m.matched_pixels;
      const double err = static_cast<double>(e[x]) - g[x];
      abs_rel += std::abs(err) / g[x];
      sq += err * err;
      within += std::max(e[x] / g[x], g[x] / e[x]) < 1.25f ? 1 : 0;
      if (o.fx_baseline_px_m > 0.0 &&
          std::abs(o.fx_baseline_px_m / e[x] - o.fx_baseline_px_m / g[x]) > o.bad_threshold_px)
        ++bad;
    }
  }
  if (m.gt_pixels > 0) m.completeness = static_cast<double>(m.matched_pixels) / m.gt_pixels;
  if (m.matched_pixels > 0) {
    abs_rel /= m.matched_pixels;
    m.abs_rel = abs_rel;
    m.rmse_m = std::sqrt(sq / m.matched_pixels);
    m.delta_1_25 = static_cast<double>(within) / m.matched_pixels;
  }
  if (o.fx_baseline_px_m > 0.0 && m.gt_pixels > 0)
    m.bad_disparity = static_cast<double>(bad) / m.gt_pixels;

  if (camera.width == 0 || o.max_planes == 0 || m.gt_pixels < 100) return m;
  // Planar regions of the ground truth, largest first.
  const cv::Mat gt_pts = DepthToPointsCamera(gt_depth_m, camera);
  const cv::Mat est_pts = DepthToPointsCamera(depth_m, camera);
  std::vector<Eigen::Vector3d> pts;
  std::vector<double> tol;
  std::vector<cv::Point> pix;
  for (int y = 0; y < gt_pts.rows; ++y)
    for (int x = 0; x < gt_pts.cols; ++x) {
      const cv::Vec3f p = gt_pts.at<cv::Vec3f>(y, x);
      if (!std::isfinite(p[2])) continue;
      pts.emplace_back(p[0], p[1], p[2]);
      tol.push_back(std::max(o.plane_tolerance_m, o.plane_tolerance_rel * p[2]));
      pix.emplace_back(x, y);
    }
  std::mt19937 rng(12345);
  const std::size_t min_pixels = static_cast<std::size_t>(o.min_plane_fraction * m.gt_pixels);
  for (int k = 0; k < o.max_planes && pts.size() >= std::max<std::size_t>(min_pixels, 3); ++k) {
    const std::vector<char> in = RansacPlane(pts, tol, &rng);
    cv::Mat region(gt_pts.size(), CV_8U, cv::Scalar(0));
    for (std::size_t i = 0; i < pts.size(); ++i)
      if (in[i]) region.at<std::uint8_t>(pix[i]) = 255;
    cv::Mat inside;  // distance (px) to the nearest pixel outside the region
    cv::distanceTransform(region, inside, cv::DIST_L2, 3);
    std::vector<Eigen::Vector3d> gt_in, est_in, est_interior, rest_pts;
    std::vector<double> rest_tol;
    std::vector<cv::Point> rest_pix;
    double mean_z = 0.0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      if (in[i]) {
        gt_in.push_back(pts[i]);
        mean_z += pts[i].z();
        const cv::Vec3f e = est_pts.at<cv::Vec3f>(pix[i]);
        if (std::isfinite(e[2])) {
          est_in.emplace_back(e[0], e[1], e[2]);
          if (inside.at<float>(pix[i]) >= static_cast<float>(o.plane_interior_margin_px))
            est_interior.push_back(est_in.back());
        }
      } else {
        rest_pts.push_back(pts[i]);
        rest_tol.push_back(tol[i]);
        rest_pix.push_back(pix[i]);
      }
    }
    if (gt_in.size() < std::max<std::size_t>(min_pixels, 3)) break;
    PlanarRegionStats s;
    s.pixels = static_cast<int>(gt_in.size());
    s.estimated_pixels = static_cast<int>(est_in.size());
    s.mean_depth_m = mean_z / static_cast<double>(gt_in.size());
    Eigen::Vector3d n_gt, n_est;
    double d_gt, d_est;
    FitPlane(gt_in, &n_gt, &d_gt);
    if (FitPlane(est_in, &n_est, &d_est)) {
      s.std_m = RmsToPlane(est_in, n_est, d_est);
      s.rms_to_gt_plane_m = RmsToPlane(est_in, n_gt, d_gt);
    }
    s.interior_pixels = static_cast<int>(est_interior.size());
    if (FitPlane(est_interior, &n_est, &d_est))
      s.interior_std_m = RmsToPlane(est_interior, n_est, d_est);
    m.planes.push_back(s);
    pts = std::move(rest_pts);
    tol = std::move(rest_tol);
    pix = std::move(rest_pix);
  }
  return m;
}

std::optional<double> RectifiedFxBaseline(const Scan& scan) {
  if (scan.frames.size() != 2 || scan.camera.HasDistortion()) return std::nullopt;
  const Eigen::Isometry3d T = scan.frames[0].T_base_camera.inverse() * scan.frames[1].T_base_camera;
  if ((T.linear() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6) return std::nullopt;
  const Eigen::Vector3d t = T.translation();
  if (!(std::abs(t.x()) > 0.0) || std::hypot(t.y(), t.z()) > 1e-6 * std::abs(t.x()))
    return std::nullopt;
  return scan.camera.fx * std::abs(t.x());
}

}  // namespace armeye
