// Shared by the `armeye sim render*` commands: render one scene file into a scan folder without
// destroying anything already there when it fails.
#pragma once

#include <unistd.h>
#include <chrono>
#include <filesystem>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "armeye/io/image_io.hpp"
#include "armeye/io/json.hpp"
#include "armeye/io/scan_io.hpp"
#include "armeye/sim/render.hpp"
#include "armeye/sim/scene.hpp"

namespace armeye::cli {

struct SimRenderSettings {
  bool sensor_noise = true;
  int threads = 0;
  bool force = false;       ///< replace an existing non-empty --out folder
  std::string preview_png;  ///< when set: reference image | depth | labels, half size
};

/// A side-by-side picture of a scan's reference view for people: image, colour-mapped depth,
/// labels in false colour. Half resolution.
inline cv::Mat ScanPreview(const Scan& scan) {
  const ScanFrame& ref = scan.ref();
  cv::Mat image;
  if (ref.image.channels() == 1)
    cv::cvtColor(ref.image, image, cv::COLOR_GRAY2BGR);
  else
    image = ref.image.clone();
  cv::Mat depth = ColorizeDepth(ref.gt_depth_m);
  cv::Mat labels(scan.gt.labels.size(), CV_8UC3, cv::Scalar(0, 0, 0));
  for (int v = 0; v < labels.rows; ++v)
    for (int u = 0; u < labels.cols; ++u) {
      const int id = scan.gt.labels.at<std::uint16_t>(v, u);
      if (id == 0) continue;
      labels.at<cv::Vec3b>(v, u) = cv::Vec3b(static_cast<uchar>(60 + (id * 97) % 196),
                                             static_cast<uchar>(60 + (id * 53) % 196),
                                             static_cast<uchar>(60 + (id * 151) % 196));
    }
  cv::Mat row;
  cv::hconcat(std::vector<cv::Mat>{image, depth, labels}, row);
  cv::Mat half;
  cv::resize(row, half, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
  return half;
}

/// Loads `scene_file`, renders its scan and writes it to `out`: first into a sibling temporary
/// folder, which replaces `out` only when everything was written. Refuses a non-empty `out`
/// unless settings.force. Returns a JSON summary. Throws std::runtime_error naming the file.
inline nlohmann::json RenderSceneFileToFolder(const std::filesystem::path& scene_file,
                                              const std::filesystem::path& out,
                                              const SimRenderSettings& settings) {
  namespace fs = std::filesystem;
  const auto t0 = std::chrono::steady_clock::now();
  const sim::Scene scene = sim::LoadSceneFile(scene_file);
  std::error_code ec;
  if (fs::exists(out, ec) && !settings.force &&
      !(fs::is_directory(out, ec) && fs::is_empty(out, ec)))
    throw std::runtime_error(out.string() + ": already exists and is not empty (use --force)");
  sim::ScanRenderOptions options;
  options.sensor_noise = settings.sensor_noise;
  options.threads = settings.threads;
  Scan scan;
  try {
    scan = sim::RenderScan(scene, options);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(scene_file.string() + ": " + e.what());
  }
  const auto t1 = std::chrono::steady_clock::now();
  const fs::path parent = out.has_parent_path() ? out.parent_path() : fs::path(".");
  fs::create_directories(parent, ec);
  const fs::path tmp = parent / (out.filename().string() + ".tmp-" + std::to_string(::getpid()));
  fs::remove_all(tmp, ec);
  try {
    WriteScan(scan, tmp);
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
  if (fs::exists(out, ec)) fs::remove_all(out, ec);
  if (ec) throw std::runtime_error(out.string() + ": cannot replace: " + ec.message());
  fs::rename(tmp, out, ec);
  if (ec)
    throw std::runtime_error(out.string() + ": cannot move the rendered scan in: " + ec.message());
  if (!settings.preview_png.empty()) WriteImage(settings.preview_png, ScanPreview(scan));
  const auto t2 = std::chrono::steady_clock::now();
  const double render_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
  int labelled = 0;
  {
    double max_label = 0.0;
    cv::minMaxLoc(scan.gt.labels, nullptr, &max_label);
    std::vector<bool> seen(static_cast<std::size_t>(max_label) + 1, false);
    for (auto it = scan.gt.labels.begin<std::uint16_t>(); it != scan.gt.labels.end<std::uint16_t>();
         ++it)
      if (*it && !seen[*it]) {
        seen[*it] = true;
        ++labelled;
      }
  }
  nlohmann::json j = {
      {"scene", scene.name},
      {"scene_file", scene_file.string()},
      {"out", out.string()},
      {"frames", scan.frames.size()},
      {"reference", scan.reference},
      {"width", scan.camera.width},
      {"height", scan.camera.height},
      {"primitives", scene.PrimitiveCount()},
      {"projector", scene.projector.enabled},
      {"objects_in_reference_view", labelled},
      {"render_ms", render_ms},
      {"ms_per_frame", render_ms / static_cast<double>(scan.frames.size())},
      {"write_ms", std::chrono::duration<double, std::milli>(t2 - t1).count()},
  };
  if (scan.gt.handle) j["handle"] = HandleToJson(*scan.gt.handle);
  return j;
}

}  // namespace armeye::cli
