#include "oneclick_models.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace armeye::oneclick_detail {

BinnedKde::BinnedKde(int dims, int bins, const float* lo, const float* hi)
    : dims_(dims), bins_(bins) {
  if (dims < 1 || dims > 3 || bins < 2) throw std::invalid_argument("kde: 1-3 dims, >= 2 bins");
  std::size_t total = 1;
  for (int d = 0; d < dims; ++d) {
    lo_[d] = lo[d];
    const float span = hi[d] - lo[d];
    scale_[d] = span > 0 ? static_cast<float>(bins) / span : 0.0f;
    total *= static_cast<std::size_t>(bins);
  }
  counts_.assign(total, 0.0);
}

std::size_t BinnedKde::Index(const float* x) const {
  std::size_t idx = 0;
  for (int d = 0; d < dims_; ++d) {
    int b = static_cast<int>((x[d] - lo_[d]) * scale_[d]);
    b = std::clamp(b, 0, bins_ - 1);
    idx = idx * static_cast<std::size_t>(bins_) + static_cast<std::size_t>(b);
  }
  return idx;
}

void BinnedKde::Add(const float* x) {
  counts_[Index(x)] += 1.0;
  n_ += 1.0;
}

void BinnedKde::Finish(double sigma) {
  // Separable Gaussian along each dimension of the row-major grid.
  if (sigma > 0) {
    const int r = std::max(1, static_cast<int>(std::ceil(3 * sigma)));
    std::vector<double> k(static_cast<std::size_t>(2 * r + 1));
    for (int i = -r; i <= r; ++i)
      k[static_cast<std::size_t>(i + r)] = std::exp(-0.5 * i * i / (sigma * sigma));
    std::vector<double> tmp(counts_.size());
    const std::size_t b = static_cast<std::size_t>(bins_);
    std::size_t stride = 1;
    for (int d = dims_ - 1; d >= 0; --d) {
      // The grid as outer x bins x stride: convolve along the middle index.
      const std::size_t outer = counts_.size() / (b * stride);
      std::fill(tmp.begin(), tmp.end(), 0.0);
      for (std::size_t o = 0; o < outer; ++o) {
        const std::size_t base = o * b * stride;
        for (int q = 0; q < bins_; ++q) {
          double* out = &tmp[base + static_cast<std::size_t>(q) * stride];
          for (int off = std::max(-r, -q); off <= std::min(r, bins_ - 1 - q); ++off) {
            const double kw = k[static_cast<std::size_t>(off + r)];
            const double* in = &counts_[base + static_cast<std::size_t>(q + off) * stride];
            for (std::size_t i = 0; i < stride; ++i) out[i] += kw * in[i];
          }
        }
      }
      counts_.swap(tmp);
      stride *= b;
    }
  }
  double total = 0;
  for (double c : counts_) total += c;
  const double uniform = 1.0 / static_cast<double>(counts_.size());
  neg_log_.resize(counts_.size());
  for (std::size_t i = 0; i < counts_.size(); ++i) {
    const double p = total > 0 ? 0.99 * counts_[i] / total + 0.01 * uniform : uniform;
    // -ln of the density per bin in units of the uniform density (the same for both models).
    neg_log_[i] = static_cast<float>(-std::log(p / uniform));
  }
}

EllipsoidModel BuildEllipsoidModel(const std::vector<Eigen::Vector3d>& object_points,
                                   const std::vector<Eigen::Vector3d>& scene_points,
                                   const EllipsoidFitOptions& options, double min_sigma_fraction) {
  EllipsoidModel m;
  m.ellipsoid = FitEllipsoid(object_points, options);
  if (!m.ellipsoid.valid || scene_points.empty()) return m;
  // Sign convention of 4.3: inside negative; the object is small against the scene, so more
  // negative than positive scene points means the sign is reversed.
  int neg = 0;
  for (const auto& p : scene_points) neg += m.ellipsoid.Algebraic(p) < 0;
  m.sign = 2 * neg > static_cast<int>(scene_points.size()) ? -1.0 : 1.0;
  m.min_f = 0;
  m.max_f = 0;
  for (const auto& p : scene_points) {
    const double f = m.sign * m.ellipsoid.Algebraic(p);
    m.min_f = std::min(m.min_f, f);
    m.max_f = std::max(m.max_f, f);
  }
  double s2 = 0;
  int n = 0;
  for (const auto& p : object_points) {
    const double f = m.sign * m.ellipsoid.Algebraic(p);
    if (f >= 0) {
      s2 += f * f;
      ++n;
    }
  }
  // sigma_al: spread of the object points outside (zero-mean), at least min_sigma_fraction of
  // |min F|: for a sphere of radius r, F / |min F| ~ 2 t / r at a distance t outside, so a
  // fraction b lets the object extend by about b r / 2 per iteration instead of freezing it to
  // the current region.
  m.sigma_al = n > 0 ? std::sqrt(s2 / n) : 0.0;
  m.sigma_al = std::max(m.sigma_al, min_sigma_fraction * std::abs(m.min_f));
  m.valid = m.sigma_al > 0 && m.min_f < 0 && m.max_f > 0;
  if (m.valid) {
    // eq. 4.6 (the Gaussian normalised as a density, 1 / (sqrt(2 pi) sigma)) and eq. 4.7.
    const double ln_p_bg = -std::log(std::max(m.max_f - m.min_f, 1e-12));
    m.half_inv_var = 0.5 / (m.sigma_al * m.sigma_al);
    m.outside_offset = std::log(std::sqrt(2 * M_PI) * m.sigma_al) + ln_p_bg;
    m.inside_value = -std::log(0.5 / std::max(std::abs(m.min_f), 1e-12)) + ln_p_bg;
  }
  return m;
}

}  // namespace armeye::oneclick_detail
