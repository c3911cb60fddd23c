#include "armeye/io/image_io.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "armeye/core/camera.hpp"

namespace armeye {
namespace {
std::runtime_error Error(const std::filesystem::path& path, const std::string& what) {
  return std::runtime_error(path.string() + ": " + what);
}

// The formats armeye reads, by their first bytes: PNG, JPEG, PNM (P1-P6), BMP, TIFF. cv::imread
// offers any other file to every decoder it has, and some abort the process on hostile input
// (GDCM asserts on "DICM" at offset 128), so those are refused before it runs.
bool KnownImageSignature(const std::filesystem::path& path) {
  unsigned char b[8] = {};
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return false;
  const std::size_t n = std::fread(b, 1, sizeof b, f);
  std::fclose(f);
  static const unsigned char kPng[8] = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
  if (n >= 8 && std::equal(b, b + 8, kPng)) return true;
  if (n >= 3 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF) return true;
  if (n >= 2 && b[0] == 'P' && b[1] >= '1' && b[1] <= '6') return true;
  if (n >= 2 && b[0] == 'B' && b[1] == 'M') return true;
  if (n >= 4 && ((b[0] == 'I' && b[1] == 'I' && b[2] == 42 && b[3] == 0) ||
                 (b[0] == 'M' && b[1] == 'M' && b[2] == 0 && b[3] == 42)))
    return true;
  return false;
}

cv::Mat ReadRaw(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw Error(path, "file not found");
  if (!KnownImageSignature(path))
    throw Error(path, "not a PNG, JPEG, PNM, BMP or TIFF image (corrupt or unsupported format)");
  cv::Mat m;
  try {
    m = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
    m.release();
  }
  if (m.empty()) throw Error(path, "cannot decode image (corrupt or unsupported format)");
  return m;
}
}  // namespace

cv::Mat DepthToU16(const cv::Mat& depth_m, double unit_m) {
  CV_Assert(depth_m.type() == CV_32F && unit_m > 0.0);
  cv::Mat out(depth_m.size(), CV_16U);
  for (int v = 0; v < depth_m.rows; ++v) {
    const float* d = depth_m.ptr<float>(v);
    std::uint16_t* o = out.ptr<std::uint16_t>(v);
    for (int u = 0; u < depth_m.cols; ++u) {
      const double units = IsValidDepth(d[u]) ? std::round(d[u] / unit_m) : 0.0;
      o[u] = (units >= 1.0 && units <= 65535.0) ? static_cast<std::uint16_t>(units) : 0;
    }
  }
  return out;
}

cv::Mat ReadDepthPng(const std::filesystem::path& path, double unit_m) {
  const cv::Mat raw = ReadRaw(path);
  if (raw.type() != CV_16UC1) throw Error(path, "depth must be a single-channel 16-bit PNG");
  cv::Mat depth(raw.size(), CV_32F);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int v = 0; v < raw.rows; ++v) {
    const std::uint16_t* r = raw.ptr<std::uint16_t>(v);
    float* d = depth.ptr<float>(v);
    for (int u = 0; u < raw.cols; ++u) d[u] = r[u] == 0 ? nan : static_cast<float>(r[u] * unit_m);
  }
  return depth;
}

void WriteDepthPng(const std::filesystem::path& path, const cv::Mat& depth_m, double unit_m) {
  WriteImage(path, DepthToU16(depth_m, unit_m));
}

void WriteConfidencePng(const std::filesystem::path& path, const cv::Mat& confidence) {
  cv::Mat confidence8;
  confidence.convertTo(confidence8, CV_8U, 255.0);  // saturating
  WriteImage(path, confidence8);
}

cv::Mat ReadConfidencePng(const std::filesystem::path& path) {
  const cv::Mat raw = ReadRaw(path);
  if (raw.type() != CV_8UC1) throw Error(path, "confidence must be a single-channel 8-bit PNG");
  cv::Mat confidence;
  raw.convertTo(confidence, CV_32F, 1.0 / 255.0);
  return confidence;
}

cv::Mat ReadImage8(const std::filesystem::path& path) {
  cv::Mat m = ReadRaw(path);
  if (m.depth() != CV_8U) throw Error(path, "image must be 8-bit");
  if (m.channels() == 4) cv::cvtColor(m, m, cv::COLOR_BGRA2BGR);
  if (m.channels() == 2) throw Error(path, "two-channel images are not supported");
  return m;
}

cv::Mat ReadLabelsPng(const std::filesystem::path& path) {
  cv::Mat m = ReadRaw(path);
  if (m.channels() != 1) throw Error(path, "labels must be a single-channel PNG");
  if (m.depth() == CV_8U) m.convertTo(m, CV_16U);
  if (m.type() != CV_16UC1) throw Error(path, "labels must be 8- or 16-bit");
  return m;
}

void WriteImage(const std::filesystem::path& path, const cv::Mat& image) {
  bool ok = false;
  try {
    if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
    ok = cv::imwrite(path.string(), image);
  } catch (const std::exception& e) {
    throw Error(path, std::string("cannot write image: ") + e.what());
  }
  if (!ok) throw Error(path, "cannot write image");
}

cv::Mat ColorizeDepth(const cv::Mat& depth_m, double min_m, double max_m) {
  CV_Assert(depth_m.type() == CV_32F);
  if (!(min_m < max_m)) {
    std::vector<float> valid;
    valid.reserve(depth_m.total());
    for (int v = 0; v < depth_m.rows; ++v) {
      const float* d = depth_m.ptr<float>(v);
      for (int u = 0; u < depth_m.cols; ++u)
        if (IsValidDepth(d[u])) valid.push_back(d[u]);
    }
    if (valid.empty()) return cv::Mat(depth_m.size(), CV_8UC3, cv::Scalar::all(0));
    auto at = [&](double q) {
      auto it =
          valid.begin() + static_cast<std::ptrdiff_t>(q * static_cast<double>(valid.size() - 1));
      std::nth_element(valid.begin(), it, valid.end());
      return static_cast<double>(*it);
    };
    min_m = at(0.02);
    max_m = at(0.98);
    if (!(min_m < max_m)) max_m = min_m + 1e-3;
  }
  cv::Mat gray(depth_m.size(), CV_8U), mask(depth_m.size(), CV_8U);
  for (int v = 0; v < depth_m.rows; ++v) {
    const float* d = depth_m.ptr<float>(v);
    for (int u = 0; u < depth_m.cols; ++u) {
      const bool ok = IsValidDepth(d[u]);
      const double t = ok ? std::clamp((d[u] - min_m) / (max_m - min_m), 0.0, 1.0) : 0.0;
      gray.at<std::uint8_t>(v, u) = static_cast<std::uint8_t>(std::lround(255.0 * (1.0 - t)));
      mask.at<std::uint8_t>(v, u) = ok ? 255 : 0;
    }
  }
  cv::Mat color;
  cv::applyColorMap(gray, color, cv::COLORMAP_TURBO);
  color.setTo(cv::Scalar::all(0), mask == 0);
  return color;
}

}  // namespace armeye
