#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include <opencv2/core/utility.hpp>

#include "armeye/perception/normals.hpp"

namespace armeye {
namespace {

// splitmix64: a counter-based generator, so every pixel draws its own stream from (seed, x, y)
// and a pixel's normal does not depend on which other pixels were computed (the mask).
struct PixelRng {
  std::uint64_t state;
  PixelRng(std::uint32_t seed, int x, int y)
      : state((static_cast<std::uint64_t>(seed) << 32) ^
              (static_cast<std::uint64_t>(static_cast<std::uint32_t>(y)) << 16) ^
              static_cast<std::uint64_t>(static_cast<std::uint32_t>(x)) * 0x9E3779B97F4A7C15ull) {}
  std::uint64_t Next() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, n) (Lemire's multiply-shift on 32 random bits).
  std::uint32_t Below(std::uint32_t n) {
    return static_cast<std::uint32_t>(((Next() >> 32) * static_cast<std::uint64_t>(n)) >> 32);
  }
};

}  // namespace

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
  const float scale = static_cast<float>(nb_side) / 4.0f;  // projected disk radius 2
  // Rows in parallel: every pixel draws from its own random stream and writes only its own
  // normal, so the result does not depend on the split. Each stripe has its own accumulator.
  cv::parallel_for_(cv::Range(0, points.rows), [&](const cv::Range& rows) {
    std::vector<int> votes(static_cast<std::size_t>(nb));
    std::vector<cv::Vec3f> sums(static_cast<std::size_t>(nb));
    std::vector<int> touched;
    std::vector<cv::Vec3f> nbr(
        static_cast<std::size_t>((2 * o.half_window_px + 1) * (2 * o.half_window_px + 1)));
    for (int y = rows.start; y < rows.end; ++y) {
      for (int x = 0; x < points.cols; ++x) {
        if (!mask.empty() && !mask.at<std::uint8_t>(y, x)) continue;
        const cv::Vec3f p0 = points.at<cv::Vec3f>(y, x);
        if (!std::isfinite(p0[2])) continue;
        // The valid neighbours relative to p0, and the window's extent (largest squared offset).
        std::size_t count = 0;
        float extent2 = 0;
        const int y0 = std::max(0, y - r), y1 = std::min(points.rows - 1, y + r);
        const int x0 = std::max(0, x - r), x1 = std::min(points.cols - 1, x + r);
        for (int yy = y0; yy <= y1; ++yy) {
          const cv::Vec3f* row = points.ptr<cv::Vec3f>(yy);
          for (int xx = x0; xx <= x1; ++xx) {
            const cv::Vec3f& q = row[xx];
            if (!std::isfinite(q[2]) || (xx == x && yy == y)) continue;
            const cv::Vec3f d(q[0] - p0[0], q[1] - p0[1], q[2] - p0[2]);
            extent2 = std::max(extent2, d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
            nbr[count++] = d;
          }
        }
        if (static_cast<int>(count) < o.min_points) continue;
        const float min_edge2 =
            static_cast<float>(o.min_edge_fraction * o.min_edge_fraction) * extent2;
        PixelRng rng(o.seed, x, y);
        const auto n_nbr = static_cast<std::uint32_t>(count);
        touched.clear();
        int best = -1, best_votes = 0, second_votes = 0;
        const float view_len = std::sqrt(p0.dot(p0));
        const cv::Vec3f view = p0 * (1.0f / view_len);
        for (int t = 0; t < o.triangles; ++t) {
          const cv::Vec3f& a = nbr[rng.Below(n_nbr)];
          const cv::Vec3f& b = nbr[rng.Below(n_nbr)];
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
          if (bin == best) {
            best_votes = v;
          } else if (v > best_votes) {
            second_votes = best_votes;
            best_votes = v;
            best = bin;
          } else if (v > second_votes) {
            second_votes = v;
          }
          // Boulch and Marlet's stopping rule in its exact form: stop once the remaining triangles
          // cannot change the winning bin.
          if (best_votes - second_votes > o.triangles - 1 - t) break;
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
  });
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
