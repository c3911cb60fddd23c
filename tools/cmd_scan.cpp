// armeye scan --config <file> [--scene <scene.yaml>] --out <dir>: acquire a
// scan with the arm.
#include <algorithm>
#include <cmath>
#include <csignal>
#include <iomanip>
#include <iostream>
#include <memory>
#include <stdexcept>

#include "armeye/drivers/arm.hpp"
#include "command.hpp"

namespace armeye::cli {
namespace {

std::atomic<bool> g_cancel{false};
extern "C" void OnSignal(int) {
  g_cancel = true;
}

struct ScanOptions {
  std::string config;
  std::string scene;
  std::string out;
  bool ideal_joints = false;
  bool json = false;
  bool quiet = false;
};

nlohmann::json Summary(const ScanResult& r, const std::string& camera) {
  std::vector<double> steps_mm;
  double max_offset_ms = 0.0, max_orient_deg = 0.0, max_plan_mm = 0.0;
  nlohmann::json frames = nlohmann::json::array();
  for (std::size_t i = 0; i < r.frames.size(); ++i) {
    const ScanFrameRecord& f = r.frames[i];
    if (i > 0)
      steps_mm.push_back(
          (f.T_base_camera.translation() - r.frames[i - 1].T_base_camera.translation()).norm() *
          1e3);
    max_offset_ms = std::max(max_offset_ms, std::abs(f.encoder_offset_ns) * 1e-6);
    max_orient_deg =
        std::max(max_orient_deg, f.ik_orientation_error_rad * 180.0 / 3.14159265358979);
    const double plan_mm =
        (f.T_base_camera.translation() - f.T_base_camera_planned.translation()).norm() * 1e3;
    max_plan_mm = std::max(max_plan_mm, plan_mm);
    const Eigen::Vector3d p = f.T_base_camera.translation();
    frames.push_back({{"pose", f.pose},
                      {"position_base_m", {p.x(), p.y(), p.z()}},
                      {"joints_rad", f.joints_rad},
                      {"stamp_ns", f.stamp_ns},
                      {"encoder_offset_ms", f.encoder_offset_ns * 1e-6},
                      {"planned_error_mm", plan_mm},
                      {"move_s", f.move_s}});
  }
  nlohmann::json spacing = nullptr;
  if (!steps_mm.empty()) {
    double sum = 0.0;
    for (double s : steps_mm) sum += s;
    spacing = {{"min", *std::min_element(steps_mm.begin(), steps_mm.end())},
               {"mean", sum / steps_mm.size()},
               {"max", *std::max_element(steps_mm.begin(), steps_mm.end())}};
  }
  const ControlTiming& t = r.timing;
  return {
      {"ok", r.status.ok()},
      {"reason", r.status.message()},
      {"out", r.dir.string()},
      {"frames_planned", r.frames_planned},
      {"frames_written", r.frames_written},
      {"camera", camera},
      {"spacing_mm", spacing},
      {"max_encoder_offset_ms", max_offset_ms},
      {"max_planned_position_error_mm", max_plan_mm},
      {"max_ik_orientation_error_deg", max_orient_deg},
      {"elapsed_s", r.elapsed_s},
      {"control",
       {{"rate_hz", t.rate_hz},
        {"cycles", t.cycles},
        {"overruns", t.overruns},
        {"realtime", t.realtime},
        {"latency_us",
         {{"mean", t.latency_mean_us}, {"p99", t.latency_p99_us}, {"max", t.latency_max_us}}},
        {"period_error_us",
         {{"mean", t.period_error_mean_us},
          {"p99", t.period_error_p99_us},
          {"max", t.period_error_max_us}}},
        {"io_max_us", t.io_max_us}}},
      {"frames", frames},
  };
}

void SetupScan(CLI::App& app, Run& run) {
  auto opt = std::make_shared<ScanOptions>();
  app.add_option("--config", opt->config, "Robot configuration (YAML)")->required();
  app.add_option("--scene", opt->scene,
                 "Scene to render (simulated camera); replaces simulation.scene");
  app.add_option("--out", opt->out, "Scan folder to write (armeye-scan/1)")->required();
  app.add_flag("--ideal-joints", opt->ideal_joints,
               "Use in-process ideal joints instead of the configured drives");
  app.add_flag("--quiet", opt->quiet, "No progress lines on stderr");
  app.add_flag("--json", opt->json, "Print one JSON object");
  app.footer(
      "Moves the camera through the planned poses (17 positions 1 cm "
      "apart by default), captures\n"
      "an image at each once the arm has settled, and writes the images "
      "with the camera poses\n"
      "computed from the encoder readings. A fault, timeout or missing "
      "frame stops the scan; the\n"
      "frames taken are kept and scan.yaml says why it is incomplete. "
      "Ctrl-C stops it the same way.\n\n"
      "Example: armeye scan --config configs/sim.yaml --scene "
      "configs/scenes/door/wood-lever.yaml "
      "--out /tmp/scan");
  run = [opt] {
    RobotOverrides ov;
    ov.scene_file = opt->scene;
    if (opt->ideal_joints) ov.ideal_joints = true;
    Robot robot(LoadRobotConfig(opt->config, ov));
    if (Status st = robot.Start(); !st) throw std::runtime_error(opt->config + ": " + st.message());
    g_cancel = false;
    auto old_int = std::signal(SIGINT, OnSignal);
    auto old_term = std::signal(SIGTERM, OnSignal);
    const bool verbose = !opt->quiet;
    const ScanResult r = robot.Scan(opt->out, &g_cancel, [verbose](const ScanProgress& p) {
      if (!verbose) return;
      if (p.event == ScanProgress::Event::kCaptured || p.event == ScanProgress::Event::kPlanned ||
          p.event == ScanProgress::Event::kAborted || p.event == ScanProgress::Event::kDone) {
        std::cerr << "scan: " << ScanEventName(p.event);
        if (p.pose >= 0) std::cerr << " pose " << p.pose + 1 << "/" << p.poses;
        if (!p.message.empty()) std::cerr << ": " << p.message;
        std::cerr << "\n";
      }
    });
    const std::string camera = robot.camera().description();
    robot.Stop();
    std::signal(SIGINT, old_int);
    std::signal(SIGTERM, old_term);
    const nlohmann::json j = Summary(r, camera);
    if (opt->json) {
      PrintJson(j);
    } else {
      std::cout << std::fixed << std::setprecision(2) << "scan        " << r.dir.string() << "\n"
                << "frames      " << r.frames_written << "/" << r.frames_planned << "\n";
      if (!j["spacing_mm"].is_null())
        std::cout << "spacing     " << j["spacing_mm"]["min"].get<double>() << " - "
                  << j["spacing_mm"]["max"].get<double>() << " mm (mean "
                  << j["spacing_mm"]["mean"].get<double>() << ") from the encoders\n";
      std::cout << "encoders    nearest reading within " << j["max_encoder_offset_ms"].get<double>()
                << " ms of each frame\n"
                << "control     " << r.timing.rate_hz << " Hz, " << r.timing.cycles << " cycles, "
                << "latency mean " << r.timing.latency_mean_us << " us, p99 "
                << r.timing.latency_p99_us << " us, max " << r.timing.latency_max_us << " us, "
                << r.timing.overruns << " overruns\n"
                << "time        " << r.elapsed_s << " s\n";
    }
    if (!r.status.ok())
      throw std::runtime_error("scan stopped: " + r.status.message() + " (" +
                               std::to_string(r.frames_written) + " frames kept in " + opt->out +
                               ")");
    return 0;
  };
}

}  // namespace

ARMEYE_COMMAND("scan", "Acquire a scan: move the camera through planned poses and record them",
               SetupScan);

}  // namespace armeye::cli
