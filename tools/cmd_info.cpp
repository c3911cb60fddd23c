// armeye info <scan>: what a scan holds.
#include <iomanip>
#include <iostream>
#include <memory>

#include "armeye/io/scan_io.hpp"
#include "command.hpp"

namespace armeye::cli {
namespace {

nlohmann::json Describe(const Scan& s) {
  const auto [lo, hi] = s.BaselineRangeM();
  int gt_depth_frames = 0;
  for (const ScanFrame& f : s.frames) gt_depth_frames += f.gt_depth_m.empty() ? 0 : 1;
  const cv::Mat& img = s.ref().image;
  nlohmann::json j = {
      {"name", s.name},
      {"source", s.source},
      {"frames", s.frames.size()},
      {"width", s.camera.width},
      {"height", s.camera.height},
      {"channels", img.channels()},
      {"intrinsics",
       {{"fx", s.camera.fx}, {"fy", s.camera.fy}, {"cx", s.camera.cx}, {"cy", s.camera.cy}}},
      {"distortion", s.camera.distortion},
      {"reference", s.reference},
      {"baseline_mm", {{"min", lo * 1e3}, {"max", hi * 1e3}}},
      {"depth_unit_m", s.depth_unit_m},
      {"ground_truth",
       {{"depth_frames", gt_depth_frames},
        {"reference_depth", !s.ref().gt_depth_m.empty()},
        {"labels", !s.gt.labels.empty()},
        {"handle", s.gt.handle.has_value()},
        {"appearance", !s.appearance.empty()}}},
      {"joints", s.ref().joints_rad.has_value()},
      {"stamps", s.ref().stamp_ns.has_value()},
  };
  if (!s.incomplete_reason.empty()) j["incomplete"] = s.incomplete_reason;
  return j;
}

struct InfoOptions {
  std::string scan;
  bool json = false;
};

void SetupInfo(CLI::App& app, Run& run) {
  auto opt = std::make_shared<InfoOptions>();
  app.add_option("scan", opt->scan, "Scan folder (or its scan.yaml)")->required();
  app.add_flag("--json", opt->json, "Print one JSON object");
  app.footer("Example: armeye info ../shared/data/middlebury2003-cones");
  run = [opt] {
    const Scan s = ReadScan(opt->scan);
    const nlohmann::json j = Describe(s);
    if (opt->json) {
      PrintJson(j);
      return 0;
    }
    const auto [lo, hi] = s.BaselineRangeM();
    std::cout << std::fixed << std::setprecision(2) << "scan        " << s.name << "\n"
              << "frames      " << s.frames.size() << " (reference " << s.reference << ")\n"
              << "image       " << s.camera.width << "x" << s.camera.height << ", "
              << s.ref().image.channels() << " channel(s)\n"
              << "intrinsics  fx " << s.camera.fx << "  fy " << s.camera.fy << "  cx "
              << s.camera.cx << "  cy " << s.camera.cy
              << (s.camera.HasDistortion() ? "  (distorted)" : "") << "\n"
              << "baseline    " << lo * 1e3 << " - " << hi * 1e3 << " mm from the reference\n"
              << "truth       depth in " << j["ground_truth"]["depth_frames"].get<int>() << "/"
              << s.frames.size() << " frames" << (s.gt.labels.empty() ? "" : ", instance labels")
              << (s.gt.handle ? ", handle box" : "") << (s.appearance.empty() ? "" : ", appearance")
              << "\n";
    if (!s.incomplete_reason.empty()) std::cout << "incomplete  " << s.incomplete_reason << "\n";
    return 0;
  };
}

}  // namespace

ARMEYE_COMMAND("info", "Describe a scan: frames, camera, reference, baselines, ground truth",
               SetupInfo);

}  // namespace armeye::cli
