#include "armeye/perception/handle_steps.hpp"

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <random>
#include <sstream>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "handle_components.hpp"

namespace armeye {
namespace {

bool Fail(std::string* error, const std::string& why) {
  if (error) *error = why;
  return false;
}

bool Finite(double v) {
  return std::isfinite(v);
}

// Inliers of the line {p : n . p = d}: |n . p - d| < t (eq. 2.7); xy interleaved, n points.
int CountInliers(const float* xy, std::size_t n, float nx, float ny, float d, float t) {
  int count = 0;
  for (std::size_t i = 0; i < n; ++i)
    count += std::fabs(nx * xy[2 * i] + ny * xy[2 * i + 1] - d) < t ? 1 : 0;
  return count;
}

// The sums below are float within blocks of kBlock points (combined in double) and vectorized
// by `omp simd` reductions (this file is compiled with -fopenmp-simd: no OpenMP runtime); the
// selects are on ints, which the compiler turns into masks (a float select is left as a branch).
constexpr std::size_t kBlock = 4096;

// MSAC cost sum_i min(r_i^2, s^2) and the count of the points within t of the same line.
double TruncatedCost(const float* xy, std::size_t n, float nx, float ny, float d, float s, float t,
                     int* count) {
  const float s2 = s * s, t2 = t * t;
  double total = 0.0;
  int inliers = 0;
  for (std::size_t b = 0; b < n; b += kBlock) {
    const std::size_t e = std::min(n, b + kBlock);
    float cost = 0.0f;
    int in = 0;
#pragma omp simd reduction(+ : cost, in)
    for (std::size_t i = b; i < e; ++i) {
      const float r = nx * xy[2 * i] + ny * xy[2 * i + 1] - d;
      const float r2 = r * r;
      in += r2 < t2 ? 1 : 0;
      cost += std::min(r2, s2);
    }
    total += cost;
    inliers += in;
  }
  *count = inliers;
  return total;
}

// First and second moments of the points (x[i], y[i]) within `threshold` of the line
// nx x + ny y = d: the sums of eq. 2.9.
struct LineMoments {
  double n = 0, x = 0, y = 0, xx = 0, xy = 0, yy = 0;
};
LineMoments MomentsWithin(const float* x, const float* y, std::size_t n, float nx, float ny,
                          float d, float threshold) {
  LineMoments m;
  const float threshold2 = threshold * threshold;
  for (std::size_t b = 0; b < n; b += kBlock) {
    const std::size_t e = std::min(n, b + kBlock);
    float c = 0, sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;
#pragma omp simd reduction(+ : c, sx, sy, sxx, sxy, syy)
    for (std::size_t i = b; i < e; ++i) {
      const float xi = x[i], yi = y[i];
      const float r = nx * xi + ny * yi - d;
      const int in = r * r < threshold2 ? 1 : 0;
      const float w = static_cast<float>(in);
      const float wx = w * xi, wy = w * yi;
      c += w;
      sx += wx;
      sy += wy;
      sxx += wx * xi;
      sxy += wx * yi;
      syy += wy * yi;
    }
    m.n += c;
    m.x += sx;
    m.y += sy;
    m.xx += sxx;
    m.xy += sxy;
    m.yy += syy;
  }
  return m;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Step 1.

bool DoorLineOptions::IsValid(std::string* error) const {
  if (!(inlier_threshold_m > 0.0) || !Finite(inlier_threshold_m))
    return Fail(error, "door.inlier_threshold_m must be positive");
  if (!(success_probability > 0.0 && success_probability < 1.0))
    return Fail(error, "door.success_probability must be in (0, 1)");
  if (!(assumed_inlier_ratio > 0.0 && assumed_inlier_ratio <= 1.0))
    return Fail(error, "door.assumed_inlier_ratio must be in (0, 1]");
  if (max_iterations < 1) return Fail(error, "door.max_iterations must be at least 1");
  if (min_iterations < 0) return Fail(error, "door.min_iterations must not be negative");
  if (score_points < 0) return Fail(error, "door.score_points must not be negative");
  if (refine_iterations < 0) return Fail(error, "door.refine_iterations must not be negative");
  if (!(refine_sigmas >= 0.0) || !Finite(refine_sigmas))
    return Fail(error, "door.refine_sigmas must not be negative");
  if (!(score_threshold_m >= 0.0) || !Finite(score_threshold_m))
    return Fail(error, "door.score_threshold_m must not be negative");
  if (!(max_view_angle_deg > 0.0) || !Finite(max_view_angle_deg))
    return Fail(error, "door.max_view_angle_deg must be positive");
  return true;
}

int RansacIterations(double success_probability, double inlier_ratio, int sample_size) {
  if (inlier_ratio >= 1.0) return 1;
  if (!(inlier_ratio > 0.0)) return INT_MAX;
  const double all_inliers = std::pow(inlier_ratio, sample_size);
  if (all_inliers <= 0.0) return INT_MAX;
  const double k = std::log(1.0 - success_probability) / std::log1p(-all_inliers);  // eq. A.1
  if (!(k < static_cast<double>(INT_MAX))) return INT_MAX;
  return std::max(1, static_cast<int>(std::ceil(k)));
}

bool FitDoorLine(const std::vector<Eigen::Vector2f>& points, const DoorLineOptions& options,
                 DoorLine* line, const Eigen::Vector2d& view_direction_xy) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("FitDoorLine: " + why);
  const std::size_t n = points.size();
  if (n < 2) return false;
  static_assert(sizeof(Eigen::Vector2f) == 2 * sizeof(float));
  const float* xy = points.data()->data();
  auto x = [xy](std::size_t i) { return xy[2 * i]; };
  auto y = [xy](std::size_t i) { return xy[2 * i + 1]; };
  const float t = static_cast<float>(options.inlier_threshold_m);
  const float s = static_cast<float>(options.ScoreThresholdM());
  std::mt19937_64 rng(options.seed);
  std::uniform_int_distribution<std::size_t> pick(0, n - 1);

  int best = 0;
  double best_cost = INFINITY;
  float best_nx = 0, best_ny = 0, best_d = 0;
  // The scoring sample: every stride-th point.
  std::vector<Eigen::Vector2f> sample;
  const float* score_xy = xy;
  std::size_t score_n = n;
  if (options.score_points > 0 && n > static_cast<std::size_t>(options.score_points)) {
    const std::size_t stride = (n + options.score_points - 1) / options.score_points;
    for (std::size_t i = 0; i < n; i += stride) sample.push_back(points[i]);
    score_xy = sample.data()->data();
    score_n = sample.size();
  }
  auto iterations_for = [&](double w) {
    return std::min(
        options.max_iterations,
        std::max(options.min_iterations, RansacIterations(options.success_probability, w, 2)));
  };
  // The view prior: |n . v| >= cos(max angle) for the unit viewing direction v.
  const bool use_prior = options.max_view_angle_deg < 90.0 && view_direction_xy.allFinite() &&
                         view_direction_xy.norm() > 1e-12;
  const Eigen::Vector2d view = use_prior ? view_direction_xy.normalized() : Eigen::Vector2d::Zero();
  const double min_facing = std::cos(options.max_view_angle_deg * M_PI / 180.0);
  int needed = iterations_for(options.assumed_inlier_ratio);
  int iterations = 0;
  while (iterations < needed) {
    ++iterations;
    const std::size_t a = pick(rng);
    const std::size_t b = pick(rng);
    const double dx = static_cast<double>(x(b)) - x(a), dy = static_cast<double>(y(b)) - y(a);
    const double len = std::hypot(dx, dy);
    if (len < 1e-9) continue;  // same point twice: no line
    // Eq. 2.8 rotates p_b - p_a by 90 degrees (the printed matrix [0 -1; -1 0] is a reflection,
    // which is not perpendicular; the rotation [0 -1; 1 0] is what the text describes).
    const float nx = static_cast<float>(-dy / len), ny = static_cast<float>(dx / len);
    if (use_prior && std::fabs(nx * view.x() + ny * view.y()) < min_facing) continue;
    const float d = nx * x(a) + ny * y(a);
    int count = 0;
    double cost = 0.0;
    if (options.truncated_quadratic_score) {
      cost = TruncatedCost(score_xy, score_n, nx, ny, d, s, t, &count);
    } else {
      count = CountInliers(score_xy, score_n, nx, ny, d, t);
      cost = -count;
    }
    if (cost < best_cost) {
      best_cost = cost;
      best = count;
      best_nx = nx;
      best_ny = ny;
      best_d = d;
      const double w = std::max(options.assumed_inlier_ratio, static_cast<double>(count) / score_n);
      needed = iterations_for(w);
    }
  }
  if (!std::isfinite(best_cost)) return false;  // no sample gave a line (or faced the camera)
  if (best < 2 && score_n == n) return false;
  if (CountInliers(xy, n, best_nx, best_ny, best_d, t) < 2) return false;

  // Eqs. 2.9-2.10: the normal is the smallest eigenvector of the inliers' covariance.
  double nx = best_nx, ny = best_ny, d = best_d;
  Eigen::Vector2d centroid(nx * d, ny * d);
  double threshold = t, sigma = 0.0;
  std::vector<float> residuals;
  int previous_count = -1;
  double previous_threshold = -1.0;
  // The refinements visit only the candidates: the points within t + margin of a reference line.
  // While the current line stays within `margin` of the reference over every point (|dn| P +
  // |dn . o - dd| < margin, P the points' largest distance from o), no other point can be within
  // the threshold (<= t) of it, so the inliers are those of a pass over all points; otherwise the
  // candidates are gathered again around the current line.
  const double margin = 2.0 * t;
  const double ox = x(0), oy = y(0);
  float reach2 = 0.0f;  // P^2 (float, so the loop vectorizes; widened below for its rounding)
  {
    const float fox = x(0), foy = y(0);
#pragma omp simd reduction(max : reach2)
    for (std::size_t i = 0; i < n; ++i) {
      const float ex = x(i) - fox, ey = y(i) - foy;
      reach2 = std::max(reach2, ex * ex + ey * ey);
    }
  }
  const double reach = 1.0001 * std::sqrt(static_cast<double>(reach2)) + 1e-6;
  // The residual spread is taken on every stride-th point; (ux, uy) are those candidates. The
  // candidates are kept as float coordinates relative to their mean (gx, gy), contiguous, so
  // that the refinements' sums (MomentsWithin) vectorize without losing the door's millimetres.
  const std::size_t stride = std::max<std::size_t>(1, n / 5000);
  std::vector<std::uint32_t> candidates, sampled;
  std::vector<float> cx, cy, ux, uy;
  double gx = 0.0, gy = 0.0;
  double ref_nx = 0.0, ref_ny = 0.0, ref_d = 0.0;
  auto gather = [&]() {
    ref_nx = nx;
    ref_ny = ny;
    ref_d = d;
    // Branch-free compaction of the points within t + margin (in float: its rounding is far
    // below the margin), then every stride-th point's test again for the sample.
    const float fnx = static_cast<float>(nx), fny = static_cast<float>(ny);
    const float fd = static_cast<float>(d), reach_t = static_cast<float>(t + margin);
    candidates.resize(n);
    std::size_t m_in = 0;
    for (std::size_t i = 0; i < n; ++i) {
      candidates[m_in] = static_cast<std::uint32_t>(i);
      m_in += std::fabs(fnx * x(i) + fny * y(i) - fd) < reach_t ? 1 : 0;
    }
    candidates.resize(m_in);
    sampled.clear();
    for (std::size_t i = 0; i < n; i += stride)
      if (std::fabs(fnx * x(i) + fny * y(i) - fd) < reach_t)
        sampled.push_back(static_cast<std::uint32_t>(i));
    double sx = 0.0, sy = 0.0;
    for (const std::uint32_t i : candidates) {
      sx += x(i);
      sy += y(i);
    }
    const double m = std::max<std::size_t>(1, candidates.size());
    gx = sx / m;
    gy = sy / m;
    auto relative = [&](const std::vector<std::uint32_t>& from, std::vector<float>* rx,
                        std::vector<float>* ry) {
      rx->resize(from.size());
      ry->resize(from.size());
      for (std::size_t k = 0; k < from.size(); ++k) {
        (*rx)[k] = static_cast<float>(x(from[k]) - gx);
        (*ry)[k] = static_cast<float>(y(from[k]) - gy);
      }
    };
    relative(candidates, &cx, &cy);
    relative(sampled, &ux, &uy);
  };
  gather();
  // The robust sigma of the latest residuals is taken (a selection, most of a refinement's cost)
  // only when it is needed: when the next threshold is clamped to t or t / 10, counting the
  // residuals on either side of the clamp's bound decides it.
  bool sigma_pending = false;
  std::vector<float> select_scratch;
  auto exact_sigma = [&]() {
    if (sigma_pending) {
      sigma = 1.4826 * detail::SelectNonNegative(residuals, residuals.size() / 2, &select_scratch);
      sigma_pending = false;
    }
    return sigma;
  };
  auto next_threshold = [&]() {
    const double td = t;
    if (sigma_pending) {
      const std::size_t half = residuals.size() / 2;  // the median is residuals[half] sorted
      std::size_t not_high = 0, low = 0;
      for (const float e : residuals) {
        const double v = options.refine_sigmas * (1.4826 * static_cast<double>(e));
        not_high += v < td ? 1 : 0;
        low += v <= 0.1 * td ? 1 : 0;
      }
      if (not_high <= half) return td;
      if (low >= half + 1) return 0.1 * td;
    }
    return std::clamp(options.refine_sigmas * exact_sigma(), 0.1 * td, td);
  };
  for (int r = 0; r < options.refine_iterations; ++r) {
    if (r > 0 && options.refine_sigmas > 0) threshold = next_threshold();
    const double dnx = nx - ref_nx, dny = ny - ref_ny;
    if (std::hypot(dnx, dny) * reach + std::fabs(dnx * ox + dny * oy - (d - ref_d)) >= margin)
      gather();
    // The line relative to (gx, gy): n . (p - g) = d - n . g.
    const float rel_d = static_cast<float>(d - nx * gx - ny * gy);
    const LineMoments mo =
        MomentsWithin(cx.data(), cy.data(), cx.size(), static_cast<float>(nx),
                      static_cast<float>(ny), rel_d, static_cast<float>(threshold));
    const int count = static_cast<int>(mo.n);
    if (count < 2) break;
    // The previous refinement's inliers again (the same count within the same threshold): the
    // fit is at its fixed point.
    if (count == previous_count && std::fabs(threshold - previous_threshold) <= 1e-3 * t) break;
    previous_count = count;
    previous_threshold = threshold;
    const Eigen::Vector2d mean_rel(mo.x / mo.n, mo.y / mo.n);
    Eigen::Matrix2d M;  // eq. 2.9
    M(0, 0) = mo.xx / mo.n - mean_rel.x() * mean_rel.x();
    M(0, 1) = M(1, 0) = mo.xy / mo.n - mean_rel.x() * mean_rel.y();
    M(1, 1) = mo.yy / mo.n - mean_rel.y() * mean_rel.y();
    const Eigen::Vector2d mean = mean_rel + Eigen::Vector2d(gx, gy);
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(M);
    const Eigen::Vector2d normal = eig.eigenvectors().col(0).normalized();  // smallest first
    // The residual spread of this fit over (a sample of) the same inliers: every stride-th point,
    // all of which within the threshold of the old line are candidates.
    const double old_nx = nx, old_ny = ny;
    nx = normal.x();
    ny = normal.y();
    centroid = mean;
    d = normal.dot(mean);
    residuals.clear();
    const float old_rel_d = rel_d, new_rel_d = static_cast<float>(d - nx * gx - ny * gy);
    const float fnx = static_cast<float>(nx), fny = static_cast<float>(ny);
    const float fonx = static_cast<float>(old_nx), fony = static_cast<float>(old_ny);
    for (std::size_t k = 0; k < ux.size(); ++k) {
      if (std::fabs(fonx * ux[k] + fony * uy[k] - old_rel_d) >= threshold) continue;
      residuals.push_back(std::fabs(fnx * ux[k] + fny * uy[k] - new_rel_d));
    }
    sigma_pending = !residuals.empty();
  }
  exact_sigma();
  line->normal = Eigen::Vector2d(nx, ny);
  line->point_m = centroid;
  line->n_inliers =
      CountInliers(xy, n, static_cast<float>(nx), static_cast<float>(ny), static_cast<float>(d), t);
  line->iterations = iterations;
  line->residual_sigma_m = sigma;
  return true;
}

int CountDoorLineInliers(const std::vector<Eigen::Vector2f>& points, const DoorLine& line,
                         double threshold_m) {
  const Eigen::Vector2d n = line.normal;
  return CountInliers(points.data()->data(), points.size(), static_cast<float>(n.x()),
                      static_cast<float>(n.y()), static_cast<float>(n.dot(line.point_m)),
                      static_cast<float>(threshold_m));
}

// ---------------------------------------------------------------------------------------------
// Step 2.

bool MeanShiftOptions::IsValid(std::string* error) const {
  if (!(bandwidth_m > 0.0) || !Finite(bandwidth_m))
    return Fail(error, "mean_shift.bandwidth_m must be positive");
  if (n_seeds < 1) return Fail(error, "mean_shift.n_seeds must be at least 1");
  if (!(support_bandwidths >= 1.0) || !Finite(support_bandwidths))
    return Fail(error, "mean_shift.support_bandwidths must be at least 1");
  if (!(bin_bandwidths > 0.0 && bin_bandwidths <= 0.5))
    return Fail(error, "mean_shift.bin_bandwidths must be in (0, 0.5]");
  if (!(convergence_m > 0.0) || !Finite(convergence_m))
    return Fail(error, "mean_shift.convergence_m must be positive");
  if (max_iterations < 1) return Fail(error, "mean_shift.max_iterations must be at least 1");
  if (!(merge_bandwidths > 0.0 && merge_bandwidths < 1.0))
    return Fail(error, "mean_shift.merge_bandwidths must be in (0, 1)");
  if (max_bins < 16) return Fail(error, "mean_shift.max_bins must be at least 16");
  return true;
}

double MeanShiftResult::LowestDensityBetween(int a, int b) const {
  if (a > b) std::swap(a, b);
  if (a < 0 || b >= static_cast<int>(modes_m.size())) return 0.0;
  double lowest = std::min(mode_density[static_cast<std::size_t>(a)],
                           mode_density[static_cast<std::size_t>(b)]);
  for (int i = a; i < b; ++i)
    lowest = std::min(lowest, valley_density[static_cast<std::size_t>(i)]);
  return lowest;
}

namespace {

// The kernel sums of eq. 2.11 on a regular grid: num(y) = sum_i w(y - x_i) x_i and
// den(y) = sum_i w(y - x_i), with w(d) = exp(-d^2 / h^2) truncated at the support.
class KernelGrid {
 public:
  KernelGrid(const std::vector<float>& values, double lo, double hi, const MeanShiftOptions& o) {
    const double h = o.bandwidth_m;
    const double support = o.support_bandwidths * h;
    bin_ = o.bin_bandwidths * h;
    const double span = (hi - lo) + 2.0 * support;
    if (span / bin_ + 2.0 > o.max_bins) bin_ = span / (o.max_bins - 2);
    nodes_ = static_cast<int>(std::ceil(span / bin_)) + 2;
    origin_ = lo - support;
    count_.assign(static_cast<std::size_t>(nodes_), 0.0);
    std::vector<double> sum(static_cast<std::size_t>(nodes_), 0.0);
    value_nodes_.resize(values.size());
    for (std::size_t i = 0; i < values.size(); ++i) {
      const int k = Node(values[i]);
      value_nodes_[i] = k;
      count_[static_cast<std::size_t>(k)] += 1.0;
      sum[static_cast<std::size_t>(k)] += values[i];
    }
    const int taps = static_cast<int>(std::floor(support / bin_));
    std::vector<double> kernel(static_cast<std::size_t>(taps) + 1);
    for (int o2 = 0; o2 <= taps; ++o2) {
      const double d = o2 * bin_ / h;
      kernel[static_cast<std::size_t>(o2)] = std::exp(-d * d);
    }
    num_.assign(static_cast<std::size_t>(nodes_), 0.0);
    den_.assign(static_cast<std::size_t>(nodes_), 0.0);
    for (int j = 0; j < nodes_; ++j) {
      const double c = count_[static_cast<std::size_t>(j)];
      if (c == 0.0) continue;
      const double s = sum[static_cast<std::size_t>(j)];
      const int from = std::max(0, j - taps), to = std::min(nodes_ - 1, j + taps);
      for (int k = from; k <= to; ++k) {
        const double w = kernel[static_cast<std::size_t>(std::abs(k - j))];
        den_[static_cast<std::size_t>(k)] += w * c;
        num_[static_cast<std::size_t>(k)] += w * s;
      }
    }
    means_ = std::move(sum);
    for (int j = 0; j < nodes_; ++j)
      if (count_[static_cast<std::size_t>(j)] > 0)
        means_[static_cast<std::size_t>(j)] /= count_[static_cast<std::size_t>(j)];
  }

  // The nearest node (lround's result for the non-negative offsets, without its libm call).
  int Node(double v) const {
    const double f = (v - origin_) / bin_;
    if (!(f > 0.0)) return 0;
    if (f >= nodes_ - 1) return nodes_ - 1;
    return static_cast<int>(f + 0.5);
  }
  double bin() const { return bin_; }
  double origin() const { return origin_; }
  /// Node(values[i]) for the values the grid was built from.
  const std::vector<int>& value_nodes() const { return value_nodes_; }
  int nodes() const { return nodes_; }
  double count(int k) const { return count_[static_cast<std::size_t>(k)]; }
  double mean(int k) const { return means_[static_cast<std::size_t>(k)]; }
  double den_at_node(int k) const { return den_[static_cast<std::size_t>(k)]; }

  // Linear interpolation of the grid sums at y.
  void Sums(double y, double* num, double* den) const {
    const double f = std::clamp((y - origin_) / bin_, 0.0, static_cast<double>(nodes_ - 1));
    const int k = std::min(static_cast<int>(f), nodes_ - 2);
    const double t = f - k;
    const std::size_t a = static_cast<std::size_t>(k), b = a + 1;
    *num = num_[a] + t * (num_[b] - num_[a]);
    *den = den_[a] + t * (den_[b] - den_[a]);
  }
  double Density(double y) const {
    double n, d;
    Sums(y, &n, &d);
    return d;
  }
  // Iterates eq. 2.11 from y until a step is below `convergence` or `max_iterations` are done.
  double Climb(double y, double convergence, int max_iterations) const {
    return Climb(y, convergence, max_iterations, [](double) { return false; });
  }
  // The same, stopping early (returning that position) as soon as stop(position) holds.
  template <typename Stop>
  double Climb(double y, double convergence, int max_iterations, Stop&& stop) const {
    for (int it = 0; it < max_iterations; ++it) {
      double n, d;
      Sums(y, &n, &d);
      if (!(d > 1e-300)) return y;
      const double next = n / d;
      if (std::fabs(next - y) < convergence || stop(next)) return next;
      y = next;
    }
    return y;
  }

 private:
  double bin_ = 0.0;
  double origin_ = 0.0;
  int nodes_ = 0;
  std::vector<double> count_, means_, num_, den_;
  std::vector<int> value_nodes_;
};

}  // namespace

MeanShiftResult MeanShift1D(const std::vector<float>& values, const MeanShiftOptions& o) {
  MeanShiftResult result;
  MeanShift1D(values, o, &result);
  return result;
}

void MeanShift1D(const std::vector<float>& values, const MeanShiftOptions& o,
                 MeanShiftResult* out) {
  std::string why;
  if (!o.IsValid(&why)) throw std::invalid_argument("MeanShift1D: " + why);
  MeanShiftResult& result = *out;
  std::vector<int> keep_labels = std::move(result.labels);
  result = MeanShiftResult{};
  result.labels = std::move(keep_labels);
  result.labels.clear();
  const std::size_t n = values.size();
  if (n == 0) return;
  // The range, and a NaN or infinity anywhere (v * 0 is then NaN, which no sum loses).
  float flo = values[0], fhi = values[0], poison = 0.0f;
#pragma omp simd reduction(min : flo) reduction(max : fhi) reduction(+ : poison)
  for (std::size_t i = 0; i < n; ++i) {
    flo = std::min(flo, values[i]);
    fhi = std::max(fhi, values[i]);
    poison += values[i] * 0.0f;
  }
  if (!std::isfinite(poison) || !std::isfinite(flo) || !std::isfinite(fhi))
    throw std::invalid_argument("MeanShift1D: a value is not finite");
  const double lo = flo, hi = fhi;
  const KernelGrid grid(values, lo, hi, o);
  result.bin_m = grid.bin();
  const double merge = o.merge_bandwidths * o.bandwidth_m;

  // Seeds evenly spaced through the sorted values: the value of rank (j + 1/2) n / S, read from
  // the cumulative histogram (a bin's mean stands for the values in it).
  const int n_seeds =
      static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(o.n_seeds), n));
  struct Trajectory {
    double start, end;
  };
  std::vector<Trajectory> seeds;
  seeds.reserve(static_cast<std::size_t>(n_seeds));
  {
    int node = 0;
    double below = 0.0;  // values in nodes before `node`
    int last_node = -1;
    double last_end = 0.0;
    for (int j = 0; j < n_seeds; ++j) {
      const double rank = std::floor((j + 0.5) * static_cast<double>(n) / n_seeds);
      while (below + grid.count(node) <= rank) below += grid.count(node++);
      if (node != last_node) {
        last_end = grid.Climb(grid.mean(node), o.convergence_m, o.max_iterations);
        last_node = node;
        seeds.push_back({grid.mean(node), last_end});
      }
    }
  }
  result.n_seeds = n_seeds;

  // Modes of the seeds: trajectory ends within `merge` of each other are one mode.
  auto group_ends = [&](std::vector<double> ends) {
    std::sort(ends.begin(), ends.end());
    std::vector<double> modes;
    std::size_t i = 0;
    while (i < ends.size()) {
      std::size_t j = i;
      double best = ends[i], best_density = grid.Density(ends[i]);
      while (j + 1 < ends.size() && ends[j + 1] - ends[j] < merge) {
        ++j;
        const double dens = grid.Density(ends[j]);
        if (dens > best_density) {
          best_density = dens;
          best = ends[j];
        }
      }
      modes.push_back(best);
      i = j + 1;
    }
    return modes;
  };
  auto nearest = [](const std::vector<double>& sorted, double v) {
    const auto it = std::lower_bound(sorted.begin(), sorted.end(), v);
    std::size_t k = static_cast<std::size_t>(it - sorted.begin());
    if (k == sorted.size() || (k > 0 && v - sorted[k - 1] < sorted[k] - v)) --k;
    return static_cast<int>(k);
  };
  std::vector<double> seed_ends;
  for (const Trajectory& t : seeds) seed_ends.push_back(t.end);
  const std::vector<double> seed_modes = group_ends(seed_ends);

  // Each seed mode's basin interval: the union of [seed, end] of its seeds (all contain the mode).
  std::vector<double> basin_lo(seed_modes), basin_hi(seed_modes);
  for (const Trajectory& t : seeds) {
    const std::size_t m = static_cast<std::size_t>(nearest(seed_modes, t.end));
    basin_lo[m] = std::min({basin_lo[m], t.start, t.end});
    basin_hi[m] = std::max({basin_hi[m], t.start, t.end});
  }

  // Values inside a basin join its mode; the rest climb individually (appendix B). Trajectories
  // of eq. 2.11 in 1-D keep their order, so basins are disjoint intervals; sort them by start.
  struct Basin {
    double lo, hi;
    int mode;
  };
  std::vector<Basin> basins;
  for (std::size_t m = 0; m < seed_modes.size(); ++m)
    basins.push_back({basin_lo[m], basin_hi[m], static_cast<int>(m)});
  std::sort(basins.begin(), basins.end(),
            [](const Basin& a, const Basin& b) { return a.lo < b.lo; });
  std::vector<int>& label = result.labels;  // seed-mode index first, final mode index below
  label.assign(n, -1);
  auto basin_of = [&](double v) {
    const auto it = std::upper_bound(basins.begin(), basins.end(), v,
                                     [](double x, const Basin& b) { return x < b.lo; });
    return it != basins.begin() && v <= std::prev(it)->hi ? std::prev(it)->mode : -1;
  };
  // The basin of every value of a node whose whole interval lies inside one (-1: look it up).
  std::vector<int> node_basin(static_cast<std::size_t>(grid.nodes()), -1);
  for (const Basin& b : basins) {
    const double eps = 1e-6;  // of a bin: the lookup only ever answers for interior nodes
    const int first =
        std::max(1, static_cast<int>(std::ceil((b.lo - grid.origin()) / grid.bin() + 0.5 + eps)));
    const int last =
        std::min(grid.nodes() - 2,
                 static_cast<int>(std::floor((b.hi - grid.origin()) / grid.bin() - 0.5 - eps)));
    for (int k = first; k <= last; ++k) node_basin[static_cast<std::size_t>(k)] = b.mode;
  }
  // A climb that enters a basin ends at its mode for the same reason: it stops there.
  std::vector<std::pair<std::size_t, double>> individual;
  int n_entered = 0;
  const std::vector<int>& value_nodes = grid.value_nodes();
  for (std::size_t i = 0; i < n; ++i) {
    const double v = values[i];
    label[i] = node_basin[static_cast<std::size_t>(value_nodes[i])];
    if (label[i] < 0) label[i] = basin_of(v);
    if (label[i] >= 0) continue;
    const double end = grid.Climb(v, o.convergence_m, o.max_iterations,
                                  [&](double y) { return (label[i] = basin_of(y)) >= 0; });
    if (label[i] >= 0) {
      ++n_entered;
    } else {
      individual.emplace_back(i, end);
    }
  }
  result.n_individual = static_cast<int>(individual.size()) + n_entered;
  result.n_seed_assigned = static_cast<int>(n) - result.n_individual;

  // Final modes: the seed modes plus the ends of individual climbs, grouped again.
  std::vector<double> all_ends(seed_modes);
  for (const auto& e : individual) all_ends.push_back(e.second);
  result.modes_m = group_ends(all_ends);
  std::vector<int> seed_to_final(seed_modes.size());
  for (std::size_t m = 0; m < seed_modes.size(); ++m)
    seed_to_final[m] = nearest(result.modes_m, seed_modes[m]);
  for (std::size_t i = 0; i < n; ++i)
    if (label[i] >= 0) label[i] = seed_to_final[static_cast<std::size_t>(label[i])];
  for (const auto& e : individual) label[e.first] = nearest(result.modes_m, e.second);

  const std::size_t n_modes = result.modes_m.size();
  result.counts.assign(n_modes, 0);
  for (int l : result.labels) ++result.counts[static_cast<std::size_t>(l)];
  for (double m : result.modes_m) result.mode_density.push_back(grid.Density(m));
  for (std::size_t m = 0; m + 1 < n_modes; ++m) {
    double lowest = std::min(result.mode_density[m], result.mode_density[m + 1]);
    for (int k = grid.Node(result.modes_m[m]); k <= grid.Node(result.modes_m[m + 1]); ++k)
      lowest = std::min(lowest, grid.den_at_node(k));
    result.valley_density.push_back(lowest);
  }
}

// ---------------------------------------------------------------------------------------------
// Step 3.

int LabelClusterComponents(const cv::Mat& cluster_ids, cv::Mat* component_ids,
                           std::vector<ComponentStats>* stats) {
  if (cluster_ids.type() != CV_32S)
    throw std::invalid_argument("LabelClusterComponents: cluster ids must be CV_32S");
  const cv::Mat ids = cluster_ids.isContinuous() ? cluster_ids : cluster_ids.clone();
  const int rows = ids.rows, cols = ids.cols;
  const int* id = ids.ptr<int>();
  component_ids->create(rows, cols, CV_32S);
  int* labels = component_ids->ptr<int>();
  // Run-based labelling: the horizontal runs of one cluster id, each joined (union-find, the
  // root being the smaller index, so the first in raster order) to the runs of the same id in
  // the row above that touch it under 8-connectivity (columns overlapping when widened by one).
  struct Run {
    int row, begin, end, cluster;  // columns [begin, end)
  };
  std::vector<Run> runs;
  std::vector<int> parent;
  auto find = [&](int a) {
    while (parent[static_cast<std::size_t>(a)] != a) {
      int& up = parent[static_cast<std::size_t>(a)];
      up = parent[static_cast<std::size_t>(up)];  // path halving
      a = up;
    }
    return a;
  };
  std::size_t above_begin = 0, above_end = 0;  // the previous row's runs
  for (int r = 0; r < rows; ++r) {
    const int* row = id + r * cols;
    const std::size_t row_begin = runs.size();
    for (int c = 0; c < cols;) {
      const int cluster = row[c];
      int end = c + 1;
      while (end < cols && row[end] == cluster) ++end;
      if (cluster >= 0) {
        const int k = static_cast<int>(runs.size());
        runs.push_back({r, c, end, cluster});
        parent.push_back(k);
        // Runs above are sorted by column: skip those ending before c - 1, visit those
        // starting at or before end.
        while (above_begin < above_end && runs[above_begin].end < c) ++above_begin;
        for (std::size_t j = above_begin; j < above_end && runs[j].begin <= end; ++j) {
          if (runs[j].cluster != cluster) continue;
          const int ra = find(static_cast<int>(j)), rb = find(k);
          if (ra < rb) {
            parent[static_cast<std::size_t>(rb)] = ra;
          } else if (rb < ra) {
            parent[static_cast<std::size_t>(ra)] = rb;
          }
        }
      }
      c = end;
    }
    above_begin = row_begin;
    above_end = runs.size();
  }
  // Compact labels in raster order (a root precedes its members), then the image and the stats.
  // parent[k] <= k always, so one ascending pass points every run at its root, and a second
  // turns roots into labels in place (a member copies the label already in its root's slot).
  for (std::size_t k = 0; k < runs.size(); ++k)
    parent[k] = parent[static_cast<std::size_t>(parent[k])];
  int n = 0;
  std::vector<int>& label_of = parent;
  for (std::size_t k = 0; k < runs.size(); ++k) {
    const int root = parent[k];
    label_of[k] = root == static_cast<int>(k) ? n++ : label_of[static_cast<std::size_t>(root)];
  }
  std::fill(labels, labels + rows * cols, -1);
  stats->assign(static_cast<std::size_t>(n), ComponentStats{});
  for (std::size_t k = 0; k < runs.size(); ++k) {
    const Run& run = runs[k];
    const int l = label_of[k];
    std::fill(labels + run.row * cols + run.begin, labels + run.row * cols + run.end, l);
    ComponentStats& st = (*stats)[static_cast<std::size_t>(l)];
    if (st.n_pixels == 0) {  // the component's first run, in raster order
      st.cluster = run.cluster;
      st.min_row = run.row;
      st.min_col = run.begin;
      st.max_col = run.end - 1;
    }
    st.n_pixels += run.end - run.begin;
    st.max_row = run.row;
    st.min_col = std::min(st.min_col, run.begin);
    st.max_col = std::max(st.max_col, run.end - 1);
  }
  return n;
}

// ---------------------------------------------------------------------------------------------
// Step 4.

OrientedBox FitHandleBox(const std::vector<Eigen::Vector3f>& points,
                         const Eigen::Vector3d& door_normal_base, double door_offset_m,
                         double round_ratio, double front_trim_fraction) {
  if (!(front_trim_fraction >= 0.0 && front_trim_fraction < 0.5))
    throw std::invalid_argument("FitHandleBox: front_trim_fraction must be in [0, 0.5)");
  const Eigen::Vector3d& n = door_normal_base;
  if (!n.allFinite() || std::fabs(n.z()) > 1e-9 || std::fabs(n.norm() - 1.0) > 1e-6) {
    std::ostringstream why;
    why << "FitHandleBox: the door normal must be unit and horizontal, got [" << n.transpose()
        << "]";
    throw std::invalid_argument(why.str());
  }
  OrientedBox box;
  if (points.empty()) {
    box.size_m.setZero();
    return box;
  }
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d across(-n.y(), n.x(), 0.0);  // up x n: first row of eq. 2.12
  // Eqs. 2.12-2.14: 2-D projection onto the door, centroid and covariance.
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  Eigen::Matrix2d sum_sq = Eigen::Matrix2d::Zero();
  for (const Eigen::Vector3f& pf : points) {
    const Eigen::Vector3d p = pf.cast<double>();
    const Eigen::Vector2d q(across.dot(p), p.z());
    sum += q;
    sum_sq += q * q.transpose();
  }
  const double count = static_cast<double>(points.size());
  const Eigen::Vector2d mean = sum / count;
  const Eigen::Matrix2d M = sum_sq / count - mean * mean.transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(M);
  Eigen::Vector2d e1 = eig.eigenvectors().col(1);  // largest eigenvalue last
  if (eig.eigenvalues()(1) <= 0.0 || eig.eigenvalues()(0) >= round_ratio * eig.eigenvalues()(1))
    e1 = Eigen::Vector2d::UnitX();  // round: the horizontal door direction
  // A canonical sign: the long axis points along +across, or up when it is vertical.
  if (e1.x() < -1e-12 || (std::fabs(e1.x()) <= 1e-12 && e1.y() < 0)) e1 = -e1;
  // Eq. 2.15: back to the base frame.
  const Eigen::Vector3d long_axis = (across * e1.x() + up * e1.y()).normalized();
  Eigen::Vector3d second = n.cross(long_axis);  // right-handed: long x second = n
  box.axes.row(0) = long_axis.transpose();
  box.axes.row(1) = second.transpose();
  box.axes.row(2) = n.transpose();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
  for (const Eigen::Vector3f& pf : points) {
    const Eigen::Vector3d local = box.axes * pf.cast<double>();
    lo = lo.cwiseMin(local);
    hi = hi.cwiseMax(local);
  }
  const std::size_t trim = static_cast<std::size_t>(
      std::floor(front_trim_fraction * static_cast<double>(points.size())));
  if (trim > 0) {
    // The front face at the (1 - front_trim_fraction) quantile of the offsets along the normal.
    std::vector<double> out(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) out[i] = n.dot(points[i].cast<double>());
    auto high = out.end() - 1 - static_cast<std::ptrdiff_t>(trim);
    std::nth_element(out.begin(), high, out.end());
    hi.z() = *high;
  }
  // From the door plane out to the farthest point (and behind it as far as any point is).
  lo.z() = std::min(lo.z(), door_offset_m);
  hi.z() = std::max(hi.z(), door_offset_m);
  box.size_m = hi - lo;
  box.center_m = box.axes.transpose() * (0.5 * (lo + hi));
  return box;
}

// ---------------------------------------------------------------------------------------------
// Specks.

bool SpeckOptions::IsValid(std::string* error) const {
  if (!(max_jump_m > 0.0) || !Finite(max_jump_m))
    return Fail(error, "specks.max_jump_m must be positive");
  if (!(min_piece_fraction >= 0.0 && min_piece_fraction <= 1.0))
    return Fail(error, "specks.min_piece_fraction must be in [0, 1]");
  return true;
}

cv::Mat RejectSpecks(const cv::Mat& points_base_m, const cv::Mat& mask, const SpeckOptions& options,
                     int* n_removed) {
  cv::Mat kept;
  RejectSpecks(points_base_m, mask, options, &kept, n_removed);
  return kept;
}

void RejectSpecks(const cv::Mat& points_base_m, const cv::Mat& mask, const SpeckOptions& options,
                  cv::Mat* kept, int* n_removed) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("RejectSpecks: " + why);
  if (points_base_m.type() != CV_32FC3 || mask.type() != CV_8U ||
      mask.size() != points_base_m.size())
    throw std::invalid_argument("RejectSpecks: need a CV_32FC3 cloud and a CV_8U mask of its size");
  const cv::Mat pts = points_base_m.isContinuous() ? points_base_m : points_base_m.clone();
  const cv::Mat m = mask.isContinuous() ? mask : mask.clone();
  const cv::Vec3f* p = pts.ptr<cv::Vec3f>();
  const std::uint8_t* on = m.ptr<std::uint8_t>();
  const int rows = m.rows, cols = m.cols;
  auto active = [&](int i) {
    return on[i] != 0 && std::isfinite(p[i][0]) && std::isfinite(p[i][1]) && std::isfinite(p[i][2]);
  };
  kept->create(rows, cols, CV_8U);
  kept->setTo(0);
  std::uint8_t* out = kept->ptr<std::uint8_t>();
  // Only the mask's bounding rectangle matters.
  const cv::Rect roi = cv::boundingRect(m);
  if (!options.enabled) {
    for (int r = roi.y; r < roi.y + roi.height; ++r)
      for (int c = roi.x; c < roi.x + roi.width; ++c)
        out[r * cols + c] = active(r * cols + c) ? 255 : 0;
    if (n_removed) *n_removed = 0;
    return;
  }
  const float jump2 = static_cast<float>(options.max_jump_m * options.max_jump_m);
  std::vector<int> labels(static_cast<std::size_t>(roi.area()));
  const int n = detail::LabelComponents8(
      cols, roi.y, roi.y + roi.height, roi.x, roi.x + roi.width, active,
      [&](int i, int j) {
        const cv::Vec3f d = p[i] - p[j];
        return d.dot(d) <= jump2;
      },
      labels.data());
  std::vector<int> size(static_cast<std::size_t>(n), 0);
  int total = 0;  // active pixels
  for (int l : labels)
    if (l >= 0) {
      ++size[static_cast<std::size_t>(l)];
      ++total;
    }
  const int largest = n > 0 ? *std::max_element(size.begin(), size.end()) : 0;
  const double keep_from = options.min_piece_fraction * largest;
  int n_kept = 0;
  for (int r = 0; r < roi.height; ++r) {
    for (int c = 0; c < roi.width; ++c) {
      const int l = labels[static_cast<std::size_t>(r * roi.width + c)];
      if (l >= 0 && size[static_cast<std::size_t>(l)] >= keep_from) {
        out[(r + roi.y) * cols + c + roi.x] = 255;
        ++n_kept;
      }
    }
  }
  if (n_removed) *n_removed = total - n_kept;
}

}  // namespace armeye
