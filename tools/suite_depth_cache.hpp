// The reconstructed-depth cache of the suite evaluations (`eval segment --suite`,
// `eval segment-suite`): raw CV_32F (depth in metres, NaN unknown, or its confidence 0..1) after
// two int32 (width, height); <scan>.f32 and <scan>.conf.f32 per scan, valid for the depth code
// that wrote them (delete the folder when it changes).
#pragma once

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include <opencv2/core.hpp>

#include "armeye/io/scan_io.hpp"
#include "armeye/perception/depth.hpp"

namespace armeye::cli {

inline void WriteDepthCache(const std::filesystem::path& path, const cv::Mat& m) {
  std::ofstream f(path, std::ios::binary);
  const std::int32_t wh[2] = {m.cols, m.rows};
  f.write(reinterpret_cast<const char*>(wh), sizeof wh);
  const cv::Mat c = m.isContinuous() ? m : m.clone();
  f.write(reinterpret_cast<const char*>(c.data), static_cast<std::streamsize>(c.total() * 4));
  if (!f) throw std::runtime_error(path.string() + ": cannot write the depth cache");
}

/// Throws "<path>: ..." when the file is not of `expected` size or is truncated.
inline cv::Mat ReadDepthCache(const std::filesystem::path& path, cv::Size expected) {
  std::ifstream f(path, std::ios::binary);
  std::int32_t wh[2] = {0, 0};
  f.read(reinterpret_cast<char*>(wh), sizeof wh);
  if (!f || wh[0] != expected.width || wh[1] != expected.height) {
    throw std::runtime_error(path.string() + ": depth cache does not match the scan's camera size");
  }
  cv::Mat d(expected, CV_32F);
  f.read(reinterpret_cast<char*>(d.data), static_cast<std::streamsize>(d.total() * 4));
  if (!f) throw std::runtime_error(path.string() + ": truncated depth cache");
  return d;
}

/// The reference view's reconstructed depth of a scan, its confidence and the camera they are
/// on (undistorted), read from `cache_dir` when it holds both of the scan's files (named by
/// `scan_name`), else reconstructed by ReconstructDepth (and written there when cache_dir is
/// not empty). reconstruct_s: the reconstruction's wall time, 0 when read from the cache.
struct SuiteDepth {
  cv::Mat depth_m, confidence;
  PinholeCamera camera;
  double reconstruct_s = 0.0;
};

inline SuiteDepth SuiteReconstructedDepth(const Scan& scan, const std::string& scan_name,
                                          const std::string& cache_dir) {
  namespace fs = std::filesystem;
  SuiteDepth out;
  const fs::path cached =
      cache_dir.empty() ? fs::path() : fs::path(cache_dir) / (scan_name + ".f32");
  const fs::path cached_conf =
      cache_dir.empty() ? fs::path() : fs::path(cache_dir) / (scan_name + ".conf.f32");
  // A cache from before the confidence was cached is rebuilt.
  if (!cached.empty() && fs::exists(cached) && fs::exists(cached_conf)) {
    out.depth_m = ReadDepthCache(cached, scan.camera.size());
    out.confidence = ReadDepthCache(cached_conf, scan.camera.size());
    out.camera = scan.camera.Undistorted();  // the camera ReconstructDepth returns
    return out;
  }
  const auto t0 = std::chrono::steady_clock::now();
  const DepthResult d = ReconstructDepth(scan);
  out.reconstruct_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  out.depth_m = d.depth_m;
  out.confidence = d.confidence;
  out.camera = d.camera;
  if (!cached.empty()) {
    WriteDepthCache(cached, d.depth_m);
    WriteDepthCache(cached_conf, d.confidence);
  }
  return out;
}

}  // namespace armeye::cli
