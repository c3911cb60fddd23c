#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include "armeye/perception/features.hpp"

namespace armeye {
namespace {

// 1-D Gaussian and its first and second derivatives, radius ceil(3 sigma). g sums to 1; the
// derivative kernels are scaled to unit L1 norm, so every separable 2-D filter of the bank is
// L1-normalised (3.4.2).
struct Kernels1D {
  cv::Mat g, d1, d2;
};

Kernels1D MakeKernels(double sigma) {
  const int r = std::max(1, static_cast<int>(std::ceil(3.0 * sigma)));
  Kernels1D k{cv::Mat(2 * r + 1, 1, CV_32F), cv::Mat(2 * r + 1, 1, CV_32F),
              cv::Mat(2 * r + 1, 1, CV_32F)};
  double s0 = 0, s1 = 0, s2 = 0;
  std::vector<double> g(2 * r + 1), d1(2 * r + 1), d2(2 * r + 1);
  for (int i = -r; i <= r; ++i) {
    const double x = i;
    g[i + r] = std::exp(-x * x / (2 * sigma * sigma));
    s0 += g[i + r];
  }
  for (int i = -r; i <= r; ++i) {
    const double x = i;
    g[i + r] /= s0;
    d1[i + r] = -x / (sigma * sigma) * g[i + r];
    d2[i + r] = (x * x / (sigma * sigma) - 1.0) / (sigma * sigma) * g[i + r];
    s1 += std::abs(d1[i + r]);
  }
  double d2_sum = 0;
  for (double v : d2) d2_sum += v;
  for (int i = 0; i < 2 * r + 1; ++i) {
    d2[i] -= d2_sum * g[i];  // remove the truncation DC so flat patches respond 0
  }
  for (double v : d2) s2 += std::abs(v);
  for (int i = 0; i < 2 * r + 1; ++i) {
    k.g.at<float>(i) = static_cast<float>(g[i]);
    k.d1.at<float>(i) = static_cast<float>(d1[i] / s1);
    k.d2.at<float>(i) = static_cast<float>(d2[i] / s2);
  }
  return k;
}

// Two passes of a box filter approximate a Gaussian of the given sigma in O(1) per pixel.
void BoxGauss(cv::Mat& m, double sigma) {
  if (sigma < 0.5) return;
  int w = static_cast<int>(std::lround(std::sqrt(6.0 * sigma * sigma + 1.0)));
  if (w % 2 == 0) ++w;
  cv::boxFilter(m, m, -1, cv::Size(w, w), cv::Point(-1, -1), true, cv::BORDER_REFLECT);
  cv::boxFilter(m, m, -1, cv::Size(w, w), cv::Point(-1, -1), true, cv::BORDER_REFLECT);
}

}  // namespace

std::vector<cv::Mat> ComputeTextureBank(const cv::Mat& image, const FeatureOptions& options,
                                        cv::Size out_size) {
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
    throw std::invalid_argument("texture: the image must be 8-bit gray or BGR");
  }
  std::string error;
  if (!options.IsValid(&error)) throw std::invalid_argument(error);
  if (out_size.area() == 0) out_size = image.size();
  const double out_scale = static_cast<double>(out_size.width) / image.cols;

  cv::Mat gray;
  if (image.channels() == 3) {
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  } else {
    gray = image;
  }
  cv::Mat I;
  gray.convertTo(I, CV_32F, 1.0 / 255.0);
  // Patch intensity normalisation: (I - local mean) / (local std + eps).
  {
    cv::Mat mu = I.clone(), sq = I.mul(I);
    BoxGauss(mu, options.patch_norm_sigma_px);
    BoxGauss(sq, options.patch_norm_sigma_px);
    cv::Mat var = sq - mu.mul(mu);
    cv::max(var, 0.0, var);
    cv::sqrt(var, var);
    I = (I - mu) / (var + 0.02);
  }
  // Pyramid: level l has pixels 2^l wide.
  std::vector<cv::Mat> pyr = {I};
  auto level_for = [&](double sigma) {
    int l = 0;
    while (sigma / (1 << (l + 1)) >= 1.5 && l < 4) ++l;
    while (static_cast<int>(pyr.size()) <= l) {
      cv::Mat d;
      cv::pyrDown(pyr.back(), d);
      pyr.push_back(d);
    }
    return l;
  };
  std::vector<cv::Mat> bank;
  bank.reserve(static_cast<std::size_t>(options.BankSize()));
  auto emit = [&](const cv::Mat& r) {
    cv::Mat o;
    if (r.size() == out_size) {
      o = r.clone();
    } else {
      cv::resize(r, o, out_size, 0, 0, cv::INTER_LINEAR);
    }
    bank.push_back(o);
  };
  const int n_or = options.texture_orientations;
  for (double sigma : options.texture_sigmas_px) {
    const int l = level_for(sigma);
    const cv::Mat& J = pyr[static_cast<std::size_t>(l)];
    const Kernels1D k = MakeKernels(sigma / (1 << l));
    cv::Mat gx, gy, gxx, gyy, gxy;
    cv::sepFilter2D(J, gx, CV_32F, k.d1, k.g, cv::Point(-1, -1), 0, cv::BORDER_REFLECT);
    cv::sepFilter2D(J, gy, CV_32F, k.g, k.d1, cv::Point(-1, -1), 0, cv::BORDER_REFLECT);
    cv::sepFilter2D(J, gxx, CV_32F, k.d2, k.g, cv::Point(-1, -1), 0, cv::BORDER_REFLECT);
    cv::sepFilter2D(J, gyy, CV_32F, k.g, k.d2, cv::Point(-1, -1), 0, cv::BORDER_REFLECT);
    cv::sepFilter2D(J, gxy, CV_32F, k.d1, k.d1, cv::Point(-1, -1), 0, cv::BORDER_REFLECT);
    for (int o = 0; o < n_or; ++o) {  // steered first and second derivatives
      const double th = std::numbers::pi * o / n_or;
      const double c = std::cos(th), s = std::sin(th);
      emit(gx * c + gy * s);
      emit(gxx * (c * c) + gxy * (2 * c * s) + gyy * (s * s));
    }
  }
  for (double sigma : options.log_sigmas_px) {
    const int l = level_for(sigma);
    const Kernels1D k = MakeKernels(sigma / (1 << l));
    cv::Mat gxx, gyy;
    cv::sepFilter2D(pyr[static_cast<std::size_t>(l)], gxx, CV_32F, k.d2, k.g, cv::Point(-1, -1), 0,
                    cv::BORDER_REFLECT);
    cv::sepFilter2D(pyr[static_cast<std::size_t>(l)], gyy, CV_32F, k.g, k.d2, cv::Point(-1, -1), 0,
                    cv::BORDER_REFLECT);
    emit((gxx + gyy) * 0.5);
  }
  for (double sigma : options.gauss_sigmas_px) {
    const int l = level_for(sigma);
    const Kernels1D k = MakeKernels(sigma / (1 << l));
    cv::Mat g;
    cv::sepFilter2D(pyr[static_cast<std::size_t>(l)], g, CV_32F, k.g, k.g, cv::Point(-1, -1), 0,
                    cv::BORDER_REFLECT);
    emit(g);
  }
  // Contrast normalisation across the bank (Malik et al. 2001): F <- F log(1 + L / 0.03) / L,
  // L = |F|_2 per pixel; then magnitudes, smoothed by a large Gaussian (Varma-Zisserman).
  cv::Mat L(out_size, CV_32F, cv::Scalar(0));
  for (const cv::Mat& f : bank) cv::accumulateSquare(f, L);
  cv::sqrt(L, L);
  cv::Mat gain(out_size, CV_32F);
  for (int y = 0; y < out_size.height; ++y) {
    const float* l = L.ptr<float>(y);
    float* g = gain.ptr<float>(y);
    for (int x = 0; x < out_size.width; ++x) {
      g[x] = l[x] > 1e-9f ? std::log1p(l[x] / 0.03f) / l[x] : 0.0f;
    }
  }
  for (cv::Mat& f : bank) {
    f = cv::abs(f.mul(gain));
    BoxGauss(f, options.texture_smooth_sigma_px * out_scale);
  }
  return bank;
}

cv::Mat ProjectTexture(const std::vector<cv::Mat>& bank, const cv::Mat& sample_mask, int dims,
                       int max_samples) {
  if (bank.empty() || dims < 1 || dims > static_cast<int>(bank.size()) || dims > 4) {
    throw std::invalid_argument("texture projection: need 1..4 dims and a non-empty bank");
  }
  const cv::Size size = bank[0].size();
  if (sample_mask.size() != size || sample_mask.type() != CV_8U) {
    throw std::invalid_argument("texture projection: sample mask must be CV_8U of the bank size");
  }
  const int n_f = static_cast<int>(bank.size());
  std::vector<cv::Point> pts;
  cv::findNonZero(sample_mask, pts);
  if (static_cast<int>(pts.size()) < dims + 1) {
    throw std::invalid_argument("texture projection: too few seed samples for the PCA");
  }
  const std::size_t stride =
      std::max<std::size_t>(1, pts.size() / static_cast<std::size_t>(max_samples));
  Eigen::MatrixXd X(n_f, static_cast<Eigen::Index>((pts.size() + stride - 1) / stride));
  Eigen::Index c = 0;
  for (std::size_t s = 0; s < pts.size(); s += stride, ++c) {
    for (int f = 0; f < n_f; ++f) X(f, c) = bank[static_cast<std::size_t>(f)].at<float>(pts[s]);
  }
  X.conservativeResize(n_f, c);
  const Eigen::VectorXd mean = X.rowwise().mean();
  X.colwise() -= mean;
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(n_f, n_f);
  C.selfadjointView<Eigen::Lower>().rankUpdate(
      X, 1.0 / static_cast<double>(std::max<Eigen::Index>(1, c - 1)));
  C = C.selfadjointView<Eigen::Lower>();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(C);
  // Leading components: the largest eigenvalues are last.
  Eigen::MatrixXf P(dims, n_f);
  for (int d = 0; d < dims; ++d) {
    P.row(d) = es.eigenvectors().col(n_f - 1 - d).transpose().cast<float>();
  }
  const Eigen::VectorXf mf = mean.cast<float>();
  cv::Mat out(size, CV_32FC(dims));
  std::vector<const float*> rows(static_cast<std::size_t>(n_f));
  for (int y = 0; y < size.height; ++y) {
    for (int f = 0; f < n_f; ++f)
      rows[static_cast<std::size_t>(f)] = bank[static_cast<std::size_t>(f)].ptr<float>(y);
    float* o = out.ptr<float>(y);
    for (int x = 0; x < size.width; ++x) {
      float acc[4] = {0, 0, 0, 0};
      for (int f = 0; f < n_f; ++f) {
        const float v = rows[static_cast<std::size_t>(f)][x] - mf[f];
        for (int d = 0; d < dims; ++d) acc[d] += P(d, f) * v;
      }
      for (int d = 0; d < dims; ++d) o[x * dims + d] = acc[d];
    }
  }
  return out;
}

}  // namespace armeye
