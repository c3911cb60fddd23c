// armeye reconstruct <scan> --out <dir>: reference-view depth, confidence and base-frame cloud.
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>

#include <opencv2/imgproc.hpp>

#include "armeye/io/image_io.hpp"
#include "armeye/io/json.hpp"
#include "armeye/io/ply.hpp"
#include "armeye/io/scan_io.hpp"
#include "armeye/perception/depth.hpp"
#include "command.hpp"

namespace armeye::cli {
namespace {

struct ReconstructOptions {
  std::string scan;
  std::string out;
  std::string method = "fast";
  double min_depth_m = 0.0;
  double max_depth_m = 0.0;
  int max_views = DepthOptions{}.max_views;
  double max_sweep_evaluations = DepthOptions{}.max_sweep_evaluations;
  double sgm_p1 = DepthOptions{}.sgm_p1;
  double sgm_p2 = DepthOptions{}.sgm_p2;
  double min_confidence = DepthOptions{}.min_confidence;
  bool no_plane_fill = false;
  double depth_resolution_fraction = DepthOptions{}.depth_resolution_fraction;
  bool json = false;
};

nlohmann::json Summary(const Scan& scan, const DepthResult& r, const std::filesystem::path& out) {
  nlohmann::json timings = nlohmann::json::object();
  for (const DepthStageTiming& t : r.timings) timings[t.stage] = t.seconds;
  return {{"scan", scan.name},
          {"method", ToString(r.method)},
          {"frames", scan.frames.size()},
          {"width", r.depth_m.cols},
          {"height", r.depth_m.rows},
          {"depth_range_m", {r.min_depth_m, r.max_depth_m}},
          {"valid_fraction", r.valid_fraction},
          {"timings_s", timings},
          {"total_s", r.total_seconds},
          {"out", out.string()},
          {"files",
           {"depth.png", "confidence.png", "cloud.ply", "depth_color.png", "reconstruct.json"}}};
}

void SetupReconstruct(CLI::App& app, Run& run) {
  auto opt = std::make_shared<ReconstructOptions>();
  app.add_option("scan", opt->scan, "Scan folder (or its scan.yaml)")->required();
  app.add_option("--out", opt->out, "Output folder (created if missing)")->required();
  app.add_option("--method", opt->method, "fast (default) or thesis")
      ->check(CLI::IsMember({"fast", "thesis"}));
  app.add_option("--min-depth", opt->min_depth_m, "Nearest depth searched, m (0 = automatic)");
  app.add_option("--max-depth", opt->max_depth_m, "Farthest depth searched, m (0 = automatic)");
  app.add_option("--max-views", opt->max_views, "fast: other views matched (0 = all)");
  app.add_option("--max-sweep-evaluations", opt->max_sweep_evaluations,
                 "fast: cost evaluations the first sweep may take (pixels x planes x views, "
                 "default 64e6); more starts it on a finer pyramid level, slower");
  app.add_option("--sgm-p1", opt->sgm_p1, "fast: SGM penalty for one-plane steps (census bits)");
  app.add_option("--sgm-p2", opt->sgm_p2, "fast: SGM penalty for larger jumps (census bits)");
  app.add_option("--min-confidence", opt->min_confidence,
                 "fast: drop estimates whose confidence is below this (0..1; untextured guesses, "
                 "e.g. projector shadows, are at 0.1-0.4)");
  app.add_flag("--no-plane-fill", opt->no_plane_fill,
               "fast: leave untextured regions as matched instead of giving them the plane their "
               "edges agree on (confidence 0.2 in confidence.png)");
  app.add_option("--depth-resolution", opt->depth_resolution_fraction,
                 "fast: drop depths the views cannot resolve to this fraction (a change of depth "
                 "by it moves the point by < 0.5 px in every view, e.g. near the epipole of a "
                 "forward motion; default 0.1, 0 = keep all)");
  app.add_flag("--json", opt->json, "Print one JSON object");
  app.footer(
      "Writes depth.png (uint16 in the scan's depth_unit_m, 0 = none), confidence.png (8-bit, "
      "255 = 1), cloud.ply (base frame, colour), depth_color.png and reconstruct.json.\n"
      "Example: armeye reconstruct ../shared/data/holo-000-dev/scans/ref010 --out /tmp/ref010");
  run = [opt] {
    const Scan scan = ReadScan(opt->scan);
    DepthOptions o;
    ParseDepthMethod(opt->method, &o.method);
    o.min_depth_m = opt->min_depth_m;
    o.max_depth_m = opt->max_depth_m;
    o.max_views = opt->max_views;
    o.max_sweep_evaluations = opt->max_sweep_evaluations;
    o.sgm_p1 = opt->sgm_p1;
    o.sgm_p2 = opt->sgm_p2;
    o.min_confidence = opt->min_confidence;
    o.fill_flat_planes = !opt->no_plane_fill;
    o.depth_resolution_fraction = opt->depth_resolution_fraction;
    std::string why;
    if (!o.IsValid(&why)) throw std::runtime_error("reconstruct: " + why);
    DepthResult r;
    try {
      r = ReconstructDepth(scan, o);
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(opt->scan + ": " + e.what());
    }
    const std::filesystem::path out(opt->out);
    std::error_code ec;
    std::filesystem::create_directories(out, ec);
    if (ec) throw std::runtime_error(out.string() + ": cannot create the folder: " + ec.message());
    WriteDepthPng(out / "depth.png", r.depth_m, scan.depth_unit_m);
    WriteConfidencePng(out / "confidence.png", r.confidence);
    const cv::Mat colour = scan.camera.UndistortImage(scan.ref().image);
    WritePly(out / "cloud.ply", OrganizedToCloud(r.points_base, colour));
    WriteImage(out / "depth_color.png", ColorizeDepth(r.depth_m));
    const nlohmann::json j = Summary(scan, r, out);
    WriteJsonFile(out / "reconstruct.json", j);
    if (opt->json) {
      PrintJson(j);
      return 0;
    }
    std::cout << std::fixed << std::setprecision(3) << scan.name << ": " << ToString(r.method)
              << " depth of " << r.depth_m.cols << "x" << r.depth_m.rows << " from "
              << scan.frames.size() << " frames in " << r.total_seconds << " s, "
              << std::setprecision(1) << 100.0 * r.valid_fraction << "% valid, range "
              << std::setprecision(3) << r.min_depth_m << "-" << r.max_depth_m << " m\n";
    for (const DepthStageTiming& t : r.timings)
      std::cout << "  " << std::left << std::setw(18) << t.stage << std::right
                << std::setprecision(1) << 1e3 * t.seconds << " ms\n";
    std::cout << "wrote " << out.string()
              << "/{depth.png,confidence.png,cloud.ply,depth_color.png}\n";
    return 0;
  };
}

}  // namespace

ARMEYE_COMMAND("reconstruct", "Depth of the reference view from the posed images of a scan",
               SetupReconstruct);

}  // namespace armeye::cli
