// The thesis' depth recipe (2.2): TV-L1 optical flow (Zach et al. 2007) from the reference to
// every other frame, each pixel triangulated at the closest approach of its two rays
// (eqs. 2.2-2.5), the depth maps fused by a median over a 5x5xN window.
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <opencv2/imgproc.hpp>
#include <opencv2/optflow.hpp>

#include "armeye/perception/depth_triangulation.hpp"
#include "depth_internal.hpp"

namespace armeye::depth_internal {
namespace {

/// Largest image motion (px) of a point at inverse depth in [rho_min, rho_max] between the
/// reference and frame j, over the image's corners and centre.
double MaxMotionPx(const PreparedScan& p, int j, double rho_min, double rho_max) {
  const PinholeCamera& c = p.camera;
  const Eigen::Matrix3d K = c.KEigen();
  const Eigen::Isometry3d T_j_ref = p.T_ref_frame[static_cast<std::size_t>(j)].inverse();
  const Eigen::Matrix3d M = K * T_j_ref.linear() * K.inverse();
  const Eigen::Vector3d b = K * T_j_ref.translation();
  double motion = 0.0;
  for (double u : {0.0, 0.5 * c.width, c.width - 1.0})
    for (double v : {0.0, 0.5 * c.height, c.height - 1.0})
      for (double rho : {rho_min, rho_max}) {
        const Eigen::Vector3d x = M * Eigen::Vector3d(u, v, 1.0) + rho * b;
        if (x.z() > 0.0)
          motion = std::max(motion, (x.hnormalized() - Eigen::Vector2d(u, v)).norm());
      }
  return motion;
}

}  // namespace

void ReconstructThesis(const PreparedScan& p, const DepthOptions& o, DepthResult* out) {
  StageTimer timer(&out->timings);
  double lo = 0.0, hi = 0.0;
  ResolveDepthRange(p, o, &lo, &hi);
  out->min_depth_m = lo;
  out->max_depth_m = hi;
  std::vector<int> others;
  for (int j = 0; j < static_cast<int>(p.gray.size()); ++j)
    if (j != p.reference && p.baseline_m[static_cast<std::size_t>(j)] >= 1e-4) others.push_back(j);
  timer.Mark("range");

  const int W = p.camera.width, H = p.camera.height;
  const cv::Mat& ref = p.gray[static_cast<std::size_t>(p.reference)];
  std::vector<cv::Mat> depth_maps(others.size());
  const Eigen::Matrix3d K_inv = p.camera.KEigen().inverse();
  const double min_angle_rad = o.min_ray_angle_deg * M_PI / 180.0;
  // One TV-L1 pair per task; OpenCV runs nested parallel loops serially, so the pairs use the
  // cores and each flow is computed exactly as on its own.
  cv::parallel_for_(cv::Range(0, static_cast<int>(others.size())), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) {
      const int j = others[static_cast<std::size_t>(i)];
      int scales = o.tvl1_scales;
      if (scales == 0) {
        // Scale step 0.5 with enough levels that the largest motion is <= 2 px on the coarsest,
        // and the coarsest image keeps >= 16 px on its short side.
        const double motion = MaxMotionPx(p, j, 1.0 / hi, 1.0 / lo);
        scales = 1 + static_cast<int>(std::ceil(std::log2(std::max(2.0, motion) / 2.0)));
        const int size_cap = 1 + static_cast<int>(std::floor(std::log2(std::min(W, H) / 16.0)));
        scales = std::clamp(scales, 3, std::max(3, size_cap));
      }
      auto tvl1 =
          cv::optflow::DualTVL1OpticalFlow::create(0.25, 0.15, 0.3, scales, 5, 0.01, 30, 10, 0.5);
      cv::Mat flow;
      tvl1->calc(ref, p.gray[static_cast<std::size_t>(j)], flow);
      const Eigen::Isometry3d& T_ref_j = p.T_ref_frame[static_cast<std::size_t>(j)];
      cv::Mat depth(H, W, CV_32F, std::numeric_limits<float>::quiet_NaN());
      for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) {
          const cv::Point2f f = flow.at<cv::Point2f>(y, x);
          const Eigen::Vector3d v = K_inv * Eigen::Vector3d(x, y, 1.0);
          const Eigen::Vector3d v_prime =
              T_ref_j.linear() * (K_inv * Eigen::Vector3d(x + f.x, y + f.y, 1.0));
          const auto pt =
              TriangulateClosestApproach(v, v_prime, T_ref_j.translation(), min_angle_rad);
          if (pt && pt->z() > 0.0) depth.at<float>(y, x) = static_cast<float>(pt->z());
        }
      depth_maps[static_cast<std::size_t>(i)] = depth;
    }
  });
  timer.Mark("flow_triangulate");

  // Median over the (2r+1) x (2r+1) x N window of finite depths; confidence = share of the
  // window's samples within 2% of the median.
  const int r = o.median_radius_px;
  out->depth_m = cv::Mat(H, W, CV_32F, std::numeric_limits<float>::quiet_NaN());
  out->confidence = cv::Mat::zeros(H, W, CV_32F);
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& rows) {
    std::vector<float> window;
    for (int y = rows.start; y < rows.end; ++y)
      for (int x = 0; x < W; ++x) {
        window.clear();
        int total = 0;
        for (const cv::Mat& d : depth_maps)
          for (int yy = std::max(0, y - r); yy <= std::min(H - 1, y + r); ++yy) {
            const float* row = d.ptr<float>(yy);
            for (int xx = std::max(0, x - r); xx <= std::min(W - 1, x + r); ++xx) {
              ++total;
              if (std::isfinite(row[xx])) window.push_back(row[xx]);
            }
          }
        if (window.empty()) continue;
        auto mid = window.begin() + static_cast<std::ptrdiff_t>(window.size() / 2);
        std::nth_element(window.begin(), mid, window.end());
        const float median = *mid;
        int close = 0;
        for (float z : window) close += std::abs(z - median) <= 0.02f * median ? 1 : 0;
        out->depth_m.at<float>(y, x) = median;
        out->confidence.at<float>(y, x) = static_cast<float>(close) / static_cast<float>(total);
      }
  });
  timer.Mark("median");
}

}  // namespace armeye::depth_internal
