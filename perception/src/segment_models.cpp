#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>

#include <Eigen/Dense>

#include "segment_internal.hpp"

namespace armeye::segment_detail {

AppearanceHistogram::AppearanceHistogram(int channels, int bins_per_channel, double prior)
    : channels_(channels), bins_(bins_per_channel), prior_(prior) {
  std::size_t n = 1;
  for (int c = 0; c < channels; ++c) n *= static_cast<std::size_t>(bins_per_channel);
  counts_.assign(n, 0.0);
}

std::size_t AppearanceHistogram::Bin(const std::uint8_t* px) const {
  std::size_t b = 0;
  for (int c = 0; c < channels_; ++c) {
    b = b * static_cast<std::size_t>(bins_) + static_cast<std::size_t>(px[c] * bins_ / 256);
  }
  return b;
}

void AppearanceHistogram::Add(const std::uint8_t* px) {
  counts_[Bin(px)] += 1.0;
  total_ += 1.0;
}

void AppearanceHistogram::Finish() {
  neg_log_.resize(counts_.size());
  const double denom = total_ + prior_ * static_cast<double>(counts_.size());
  for (std::size_t i = 0; i < counts_.size(); ++i) {
    neg_log_[i] = static_cast<float>(-std::log((counts_[i] + prior_) / denom));
  }
}

void Gmm::Fit(const std::vector<float>& samples, int d, int components, int iterations,
              std::uint32_t seed) {
  d_ = d;
  weights_.clear();
  means_.clear();
  inv_cov_.clear();
  log_norm_.clear();
  const int n = static_cast<int>(samples.size()) / d;
  if (n == 0) return;
  const int K = std::max(1, std::min(components, n / (4 * d + 4)));
  auto x = [&](int i) {
    Eigen::Vector4d v = Eigen::Vector4d::Zero();
    for (int c = 0; c < d; ++c) v[c] = samples[static_cast<std::size_t>(i * d + c)];
    return v;
  };
  // Global variance sets the regularisation floor.
  Eigen::Vector4d gm = Eigen::Vector4d::Zero();
  for (int i = 0; i < n; ++i) gm += x(i);
  gm /= n;
  Eigen::Vector4d gv = Eigen::Vector4d::Zero();
  for (int i = 0; i < n; ++i) gv += (x(i) - gm).cwiseAbs2();
  gv /= n;
  const double floor_var = std::max(1e-10, 1e-3 * gv.head(d).mean());
  // k-means++ seeding.
  std::mt19937 rng(seed);
  std::vector<Eigen::Vector4d> mu;
  mu.push_back(x(static_cast<int>(rng() % static_cast<unsigned>(n))));
  std::vector<double> dmin(static_cast<std::size_t>(n), std::numeric_limits<double>::max());
  while (static_cast<int>(mu.size()) < K) {
    double total = 0;
    for (int i = 0; i < n; ++i) {
      dmin[static_cast<std::size_t>(i)] =
          std::min(dmin[static_cast<std::size_t>(i)], (x(i) - mu.back()).squaredNorm());
      total += dmin[static_cast<std::size_t>(i)];
    }
    if (!(total > 0)) break;
    double r = std::uniform_real_distribution<double>(0, total)(rng);
    int pick = n - 1;
    for (int i = 0; i < n; ++i) {
      r -= dmin[static_cast<std::size_t>(i)];
      if (r <= 0) {
        pick = i;
        break;
      }
    }
    mu.push_back(x(pick));
  }
  const int k_used = static_cast<int>(mu.size());
  std::vector<double> w(static_cast<std::size_t>(k_used), 1.0 / k_used);
  std::vector<Eigen::Matrix4d> cov(static_cast<std::size_t>(k_used), Eigen::Matrix4d::Identity());
  for (auto& c : cov) {
    c.setZero();
    for (int a = 0; a < d; ++a) c(a, a) = std::max(gv[a], floor_var);
  }
  std::vector<double> resp(static_cast<std::size_t>(n * k_used));
  auto finalize = [&]() {
    weights_.clear();
    means_.clear();
    inv_cov_.clear();
    log_norm_.clear();
    for (int k = 0; k < k_used; ++k) {
      Eigen::Matrix4d C = cov[static_cast<std::size_t>(k)];
      for (int a = 0; a < d; ++a) C(a, a) += floor_var;
      const Eigen::MatrixXd Cd = C.topLeftCorner(d, d);
      Eigen::LLT<Eigen::MatrixXd> llt(Cd);
      const Eigen::MatrixXd inv = llt.solve(Eigen::MatrixXd::Identity(d, d));
      double logdet = 0;
      for (int a = 0; a < d; ++a) logdet += 2.0 * std::log(llt.matrixL()(a, a));
      Eigen::Matrix4d I4 = Eigen::Matrix4d::Zero();
      I4.topLeftCorner(d, d) = inv;
      weights_.push_back(w[static_cast<std::size_t>(k)]);
      means_.push_back(mu[static_cast<std::size_t>(k)]);
      inv_cov_.push_back(I4);
      log_norm_.push_back(std::log(std::max(1e-12, w[static_cast<std::size_t>(k)])) -
                          0.5 * (d * std::log(2 * std::numbers::pi) + logdet));
    }
  };
  finalize();
  for (int it = 0; it < iterations; ++it) {
    // E step.
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector4d xi = x(i);
      double mx = -std::numeric_limits<double>::infinity();
      for (int k = 0; k < k_used; ++k) {
        const Eigen::Vector4d dx = xi - means_[static_cast<std::size_t>(k)];
        const double l = log_norm_[static_cast<std::size_t>(k)] -
                         0.5 * dx.dot(inv_cov_[static_cast<std::size_t>(k)] * dx);
        resp[static_cast<std::size_t>(i * k_used + k)] = l;
        mx = std::max(mx, l);
      }
      double s = 0;
      for (int k = 0; k < k_used; ++k) {
        double& r = resp[static_cast<std::size_t>(i * k_used + k)];
        r = std::exp(r - mx);
        s += r;
      }
      for (int k = 0; k < k_used; ++k) resp[static_cast<std::size_t>(i * k_used + k)] /= s;
    }
    // M step.
    for (int k = 0; k < k_used; ++k) {
      double nk = 0;
      Eigen::Vector4d m = Eigen::Vector4d::Zero();
      for (int i = 0; i < n; ++i) {
        const double r = resp[static_cast<std::size_t>(i * k_used + k)];
        nk += r;
        m += r * x(i);
      }
      if (nk < 1e-6) continue;
      m /= nk;
      Eigen::Matrix4d C = Eigen::Matrix4d::Zero();
      for (int i = 0; i < n; ++i) {
        const Eigen::Vector4d dx = x(i) - m;
        C += resp[static_cast<std::size_t>(i * k_used + k)] * dx * dx.transpose();
      }
      mu[static_cast<std::size_t>(k)] = m;
      cov[static_cast<std::size_t>(k)] = C / nk;
      w[static_cast<std::size_t>(k)] = nk / n;
    }
    finalize();
  }
}

float Gmm::NegLogLikelihood(const float* x) const {
  if (weights_.empty()) return 50.0f;
  Eigen::Vector4d v = Eigen::Vector4d::Zero();
  for (int c = 0; c < d_; ++c) v[c] = x[c];
  double mx = -std::numeric_limits<double>::infinity();
  double ls[16];
  const int K = static_cast<int>(weights_.size());
  for (int k = 0; k < K; ++k) {
    const Eigen::Vector4d dx = v - means_[static_cast<std::size_t>(k)];
    ls[k] = log_norm_[static_cast<std::size_t>(k)] -
            0.5 * dx.dot(inv_cov_[static_cast<std::size_t>(k)] * dx);
    mx = std::max(mx, ls[k]);
  }
  double s = 0;
  for (int k = 0; k < K; ++k) s += std::exp(ls[k] - mx);
  const double nll = -(mx + std::log(s));
  return static_cast<float>(std::min(nll, 50.0));
}

}  // namespace armeye::segment_detail
