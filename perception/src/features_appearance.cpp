#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include "armeye/perception/features.hpp"

namespace armeye {

bool FeatureOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = "features: " + m;
    return false;
  };
  if (median_ksize < 1 || median_ksize % 2 == 0) return fail("median_ksize must be odd and >= 1");
  if (texture_orientations < 1) return fail("texture_orientations must be >= 1");
  for (const auto* v : {&texture_sigmas_px, &log_sigmas_px, &gauss_sigmas_px}) {
    for (double s : *v) {
      if (!(s > 0.0) || !std::isfinite(s)) return fail("filter sigmas must be positive");
    }
  }
  if (BankSize() < 3) return fail("the texture bank needs at least 3 filters");
  if (!(texture_smooth_sigma_px >= 0.0)) return fail("texture_smooth_sigma_px must be >= 0");
  if (!(patch_norm_sigma_px > 0.0)) return fail("patch_norm_sigma_px must be positive");
  if (curvature_half_window_px < 1) return fail("curvature_half_window_px must be >= 1");
  const int window = (2 * curvature_half_window_px + 1) * (2 * curvature_half_window_px + 1);
  if (curvature_min_points < 3 || curvature_min_points > window) {
    return fail("curvature_min_points must be in [3, window size]");
  }
  return true;
}

int FeatureOptions::BankSize() const {
  return 2 * texture_orientations * static_cast<int>(texture_sigmas_px.size()) +
         static_cast<int>(log_sigmas_px.size() + gauss_sigmas_px.size());
}

cv::Mat ComputeAppearance(const cv::Mat& image, const FeatureOptions& options) {
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
    throw std::invalid_argument("appearance: the image must be 8-bit gray or BGR");
  }
  cv::Mat filtered;
  if (options.median_ksize > 1) {
    cv::medianBlur(image, filtered, options.median_ksize);
  } else {
    filtered = image.clone();
  }
  if (image.channels() == 1) return filtered;
  cv::Mat out;
  switch (options.color) {
    case ColorSpace::kLab:
      cv::cvtColor(filtered, out, cv::COLOR_BGR2Lab);
      return out;
    case ColorSpace::kHsv:
      cv::cvtColor(filtered, out, cv::COLOR_BGR2HSV_FULL);
      return out;
    case ColorSpace::kGray:
      cv::cvtColor(filtered, out, cv::COLOR_BGR2GRAY);
      return out;
  }
  return out;
}

cv::Mat DepthGradientMagnitude(const cv::Mat& depth_m, float unknown_edge) {
  if (depth_m.empty() || depth_m.type() != CV_32F) {
    throw std::invalid_argument("depth gradient: depth must be CV_32F metres");
  }
  cv::Mat valid(depth_m.size(), CV_8U);
  cv::Mat filled(depth_m.size(), CV_32F);
  for (int y = 0; y < depth_m.rows; ++y) {
    const float* d = depth_m.ptr<float>(y);
    std::uint8_t* v = valid.ptr<std::uint8_t>(y);
    float* f = filled.ptr<float>(y);
    for (int x = 0; x < depth_m.cols; ++x) {
      v[x] = IsValidDepth(d[x]) ? 255 : 0;
      f[x] = v[x] ? d[x] : 0.0f;
    }
  }
  cv::Mat gx, gy;
  cv::Sobel(filled, gx, CV_32F, 1, 0, 3, 1.0 / 8.0);
  cv::Sobel(filled, gy, CV_32F, 0, 1, 3, 1.0 / 8.0);
  cv::Mat all_valid, any_valid;
  cv::erode(valid, all_valid, cv::Mat(), cv::Point(-1, -1), 1, cv::BORDER_REPLICATE);
  cv::dilate(valid, any_valid, cv::Mat(), cv::Point(-1, -1), 1, cv::BORDER_REPLICATE);
  cv::Mat mag(depth_m.size(), CV_32F, cv::Scalar(0));
  for (int y = 0; y < depth_m.rows; ++y) {
    const float* d = depth_m.ptr<float>(y);
    const float* px = gx.ptr<float>(y);
    const float* py = gy.ptr<float>(y);
    const std::uint8_t* a = all_valid.ptr<std::uint8_t>(y);
    const std::uint8_t* n = any_valid.ptr<std::uint8_t>(y);
    const std::uint8_t* v = valid.ptr<std::uint8_t>(y);
    float* m = mag.ptr<float>(y);
    for (int x = 0; x < depth_m.cols; ++x) {
      if (a[x]) {
        m[x] = std::sqrt(px[x] * px[x] + py[x] * py[x]) / d[x];
      } else if (!v[x] && n[x]) {
        m[x] = unknown_edge;
      }
    }
  }
  return mag;
}

double KittlerIllingworthThreshold(const cv::Mat& values, const cv::Mat& mask, int bins) {
  if (values.empty() || values.type() != CV_32F) {
    throw std::invalid_argument("Kittler-Illingworth: values must be CV_32F");
  }
  if (!mask.empty() && (mask.size() != values.size() || mask.type() != CV_8U)) {
    throw std::invalid_argument("Kittler-Illingworth: mask must be CV_8U of the values' size");
  }
  std::vector<float> v;
  v.reserve(values.total());
  for (int y = 0; y < values.rows; ++y) {
    const float* p = values.ptr<float>(y);
    const std::uint8_t* m = mask.empty() ? nullptr : mask.ptr<std::uint8_t>(y);
    for (int x = 0; x < values.cols; ++x) {
      if ((!m || m[x]) && std::isfinite(p[x])) v.push_back(p[x]);
    }
  }
  if (v.size() < 16) return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end());
  const auto k = static_cast<std::ptrdiff_t>(0.995 * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  const double hi = v[static_cast<std::size_t>(k)];
  const double lo = *std::min_element(v.begin(), v.end());
  if (!(hi > lo)) return hi;
  std::vector<double> h(static_cast<std::size_t>(bins), 0.0);
  const double scale = bins / (hi - lo);
  for (float x : v) {
    const int b = std::clamp(static_cast<int>((x - lo) * scale), 0, bins - 1);
    h[static_cast<std::size_t>(b)] += 1.0;
  }
  // Prefix sums of counts, first and second moments over bin centres.
  std::vector<double> c0(bins + 1, 0.0), c1(bins + 1, 0.0), c2(bins + 1, 0.0);
  for (int b = 0; b < bins; ++b) {
    const double g = b + 0.5;
    c0[b + 1] = c0[b] + h[b];
    c1[b + 1] = c1[b] + h[b] * g;
    c2[b + 1] = c2[b] + h[b] * g * g;
  }
  const double n = c0[bins];
  double best_j = std::numeric_limits<double>::infinity();
  int best_t = bins - 1;
  for (int t = 1; t < bins; ++t) {
    const double n1 = c0[t], n2 = n - n1;
    if (n1 < 2 || n2 < 2) continue;
    const double m1 = c1[t] / n1, m2 = (c1[bins] - c1[t]) / n2;
    const double v1 = c2[t] / n1 - m1 * m1 + 1.0 / 12.0;  // + bin quantisation variance
    const double v2 = (c2[bins] - c2[t]) / n2 - m2 * m2 + 1.0 / 12.0;
    const double p1 = n1 / n, p2 = n2 / n;
    const double j = 1.0 + (p1 * std::log(v1) + p2 * std::log(v2)) -
                     2.0 * (p1 * std::log(p1) + p2 * std::log(p2));
    if (j < best_j) {
      best_j = j;
      best_t = t;
    }
  }
  return lo + best_t / scale;
}

}  // namespace armeye
