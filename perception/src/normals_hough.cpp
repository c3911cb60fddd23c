#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

#include "armeye/perception/normals.hpp"

namespace armeye {

bool HoughNormalOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* m) {
    if (error) *error = std::string("hough normals: ") + m;
    return false;
  };
  if (half_window_px < 1 || half_window_px > 15) return fail("half_window_px must be in [1, 15]");
  if (triangles < 1 || triangles > 1000) return fail("triangles must be in [1, 1000]");
  if (bins < 2 || bins > 256) return fail("bins must be in [2, 256]");
  if (min_points < 3) return fail("min_points must be >= 3");
  if (!(min_edge_fraction >= 0 && min_edge_fraction < 1)) {
    return fail("min_edge_fraction must be in [0, 1)");
  }
  return true;
}

cv::Mat HoughNormals(const cv::Mat& points, const HoughNormalOptions& o, const cv::Mat& mask) {
  std::string error;
  if (!o.IsValid(&error)) throw std::invalid_argument(error);
  if (points.type() != CV_32FC3)
    throw std::invalid_argument("hough normals: points must be CV_32FC3");
  if (!mask.empty() && (mask.size() != points.size() || mask.type() != CV_8U)) {
    throw std::invalid_argument("hough normals: mask must be CV_8U of the points' size");
  }
  const float nan = std::numeric_limits<float>::quiet_NaN();
  cv::Mat normals(points.size(), CV_32FC3, cv::Scalar::all(nan));
  const int r = o.half_window_px;
  // Accumulator: a bins x bins grid over the Lambert azimuthal equal-area projection
  // of the sphere around the viewing pole (every bin covers the same solid angle), holding the
  // vote count and the sum of the normals that fell in it.
  const int nb_side = o.bins;
  const int nb = nb_side * nb_side;
  std::vector<int> votes(static_cast<std::size_t>(nb));
  std::vector<cv::Vec3f> sums(static_cast<std::size_t>(nb));
  std::vector<int> touched;
  std::vector<cv::Vec3f> nbr;
  std::mt19937 rng(o.seed);
  const float scale = static_cast<float>(nb_side) / 4.0f;  // projected disk radius 2
  for (int y = 0; y < points.rows; ++y) {
    for (int x = 0; x < points.cols; ++x) {
      if (!mask.empty() && !mask.at<std::uint8_t>(y, x)) continue;
      const cv::Vec3f p0 = points.at<cv::Vec3f>(y, x);
      if (!std::isfinite(p0[2])) continue;
      nbr.clear();
      for (int dy = -r; dy <= r; ++dy) {
        const int yy = y + dy;
        if (yy < 0 || yy >= points.rows) continue;
        const cv::Vec3f* row = points.ptr<cv::Vec3f>(yy);
        for (int dx = -r; dx <= r; ++dx) {
          const int xx = x + dx;
          if (xx < 0 || xx >= points.cols || (dx == 0 && dy == 0)) continue;
          if (std::isfinite(row[xx][2])) nbr.push_back(row[xx] - p0);
        }
      }
      if (static_cast<int>(nbr.size()) < o.min_points) continue;
      float extent2 = 0;
      for (const cv::Vec3f& d : nbr) extent2 = std::max(extent2, d.dot(d));
      const float min_edge2 =
          static_cast<float>(o.min_edge_fraction * o.min_edge_fraction) * extent2;
      std::uniform_int_distribution<int> pick(0, static_cast<int>(nbr.size()) - 1);
      touched.clear();
      int best = -1, best_votes = 0;
      const float view_len = std::sqrt(p0.dot(p0));
      const cv::Vec3f view = p0 * (1.0f / view_len);
      for (int t = 0; t < o.triangles; ++t) {
        const cv::Vec3f& a = nbr[static_cast<std::size_t>(pick(rng))];
        const cv::Vec3f& b = nbr[static_cast<std::size_t>(pick(rng))];
        const cv::Vec3f ab = b - a;
        if (a.dot(a) < min_edge2 || b.dot(b) < min_edge2 || ab.dot(ab) < min_edge2) continue;
        cv::Vec3f n = a.cross(b);
        const float len = std::sqrt(n.dot(n));
        if (!(len > 0)) continue;
        n *= 1.0f / len;
        if (n.dot(view) > 0) n = -n;  // toward the camera
        // Lambert azimuthal equal-area projection with the pole at -z (toward the camera): the
        // sphere minus the antipode maps onto the disk of radius 2.
        const float m = -n[2];
        const float k = std::sqrt(2.0f / std::max(1.0f + m, 1e-6f));
        const float X = n[0] * k, Y = n[1] * k;
        const int bx = std::clamp(static_cast<int>((X + 2.0f) * scale), 0, nb_side - 1);
        const int by = std::clamp(static_cast<int>((Y + 2.0f) * scale), 0, nb_side - 1);
        const int bin = by * nb_side + bx;
        if (votes[static_cast<std::size_t>(bin)] == 0) touched.push_back(bin);
        const int v = ++votes[static_cast<std::size_t>(bin)];
        sums[static_cast<std::size_t>(bin)] += n;
        if (v > best_votes) {
          best_votes = v;
          best = bin;
        }
      }
      if (best >= 0) {
        cv::Vec3f n = sums[static_cast<std::size_t>(best)];
        const float len = std::sqrt(n.dot(n));
        if (len > 0) normals.at<cv::Vec3f>(y, x) = n * (1.0f / len);
      }
      for (int bin : touched) {
        votes[static_cast<std::size_t>(bin)] = 0;
        sums[static_cast<std::size_t>(bin)] = cv::Vec3f(0, 0, 0);
      }
    }
  }
  return normals;
}

JunctionType ClassifyJunction(const Eigen::Vector3d& p_i, const Eigen::Vector3d& n_i,
                              const Eigen::Vector3d& p_j, const Eigen::Vector3d& n_j,
                              double parallel_tolerance) {
  // Closest approach of p_i + s n_i and p_j + t n_j: minimise |w + s n_i - t n_j|^2, w = p_i - p_j.
  const Eigen::Vector3d w = p_i - p_j;
  const double a = n_i.dot(n_i), b = n_i.dot(n_j), c = n_j.dot(n_j);
  const double d = n_i.dot(w), e = n_j.dot(w);
  const double den = a * c - b * b;
  if (!(den > parallel_tolerance)) return JunctionType::kUndetermined;
  const double s = (b * e - c * d) / den;
  const double t = (a * e - b * d) / den;
  if (s > 0 && t > 0) return JunctionType::kConcave;
  if (s < 0 && t < 0) return JunctionType::kConvex;
  return JunctionType::kUndetermined;
}

}  // namespace armeye
