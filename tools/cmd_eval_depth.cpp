// armeye eval depth <scan> <depth.png>: a depth map of the reference view against the scan's
// ground truth.
#include <iomanip>
#include <iostream>
#include <memory>

#include "armeye/io/image_io.hpp"
#include "armeye/io/scan_io.hpp"
#include "armeye/perception/depth_metrics.hpp"
#include "command.hpp"

namespace armeye::cli {
namespace {

struct EvalDepthOptions {
  std::string scan;
  std::string depth;
  double unit_m = 0.0;
  double bad_threshold_px = 1.0;
  bool json = false;
};

nlohmann::json ToJson(const DepthMetrics& m) {
  nlohmann::json j = {{"gt_pixels", m.gt_pixels},
                      {"matched_pixels", m.matched_pixels},
                      {"completeness", m.completeness},
                      {"abs_rel", m.abs_rel},
                      {"rmse_m", m.rmse_m},
                      {"delta_1_25", m.delta_1_25}};
  j["bad_disparity"] = m.bad_disparity ? nlohmann::json(*m.bad_disparity) : nlohmann::json(nullptr);
  nlohmann::json planes = nlohmann::json::array();
  for (const PlanarRegionStats& p : m.planes)
    planes.push_back({{"pixels", p.pixels},
                      {"estimated_pixels", p.estimated_pixels},
                      {"mean_depth_m", p.mean_depth_m},
                      {"std_mm", 1e3 * p.std_m},
                      {"interior_pixels", p.interior_pixels},
                      {"interior_std_mm", 1e3 * p.interior_std_m},
                      {"rms_to_gt_plane_mm", 1e3 * p.rms_to_gt_plane_m}});
  j["planes"] = planes;
  return j;
}

void SetupEvalDepth(CLI::App& app, Run& run) {
  auto opt = std::make_shared<EvalDepthOptions>();
  app.add_option("scan", opt->scan, "Scan folder with ground-truth depth of the reference")
      ->required();
  app.add_option("depth", opt->depth, "Estimated depth PNG of the reference view (uint16)")
      ->required();
  app.add_option("--unit", opt->unit_m, "Unit of the PNG in metres (default: the scan's)");
  app.add_option("--bad-threshold", opt->bad_threshold_px,
                 "Disparity error (px) counted as bad on rectified pairs");
  app.add_flag("--json", opt->json, "Print one JSON object");
  app.footer(
      "Prints AbsRel, RMSE, delta<1.25 and completeness over ground-truth pixels; bad-1.0 (share "
      "of\n"
      "ground-truth pixels whose disparity is off by > 1 px, missing counted as bad) for "
      "rectified\n"
      "two-view scans; and for the largest planar regions of the ground truth the standard "
      "deviation\n"
      "of the estimated points from their fitted plane (thesis table D.1), also over the region's\n"
      "interior only (>= 5 px from its outline: the surface's noise without the outlines).\n"
      "Example: armeye eval depth ../shared/data/middlebury2003-cones /tmp/cones/depth.png");
  run = [opt] {
    const Scan scan = ReadScan(opt->scan);
    const cv::Mat& gt = scan.ref().gt_depth_m;
    if (gt.empty())
      throw std::runtime_error(opt->scan + ": frames[" + std::to_string(scan.reference) +
                               "].gt_depth: the reference view has no ground-truth depth");
    const cv::Mat depth =
        ReadDepthPng(opt->depth, opt->unit_m > 0.0 ? opt->unit_m : scan.depth_unit_m);
    if (depth.size() != gt.size())
      throw std::runtime_error(opt->depth + ": size " + std::to_string(depth.cols) + "x" +
                               std::to_string(depth.rows) + " differs from the scan's " +
                               std::to_string(gt.cols) + "x" + std::to_string(gt.rows));
    DepthEvalOptions eo;
    eo.bad_threshold_px = opt->bad_threshold_px;
    if (const auto fb = RectifiedFxBaseline(scan)) eo.fx_baseline_px_m = *fb;
    std::string why;
    if (!eo.IsValid(&why)) throw std::runtime_error("eval depth: " + why);
    const DepthMetrics m = EvaluateDepth(depth, gt, scan.camera.Undistorted(), eo);
    nlohmann::json j = ToJson(m);
    j["scan"] = scan.name;
    j["depth"] = opt->depth;
    if (opt->json) {
      PrintJson(j);
      return 0;
    }
    std::cout << std::fixed << std::setprecision(4) << scan.name << " vs " << opt->depth << "\n"
              << "  AbsRel        " << m.abs_rel << "\n"
              << "  RMSE          " << m.rmse_m << " m\n"
              << "  delta<1.25    " << m.delta_1_25 << "\n"
              << "  completeness  " << m.completeness << " (" << m.matched_pixels << " of "
              << m.gt_pixels << " ground-truth pixels)\n";
    if (m.bad_disparity)
      std::cout << "  bad-" << std::setprecision(1) << opt->bad_threshold_px << "       "
                << std::setprecision(4) << *m.bad_disparity << " (missing counted as bad)\n";
    for (std::size_t i = 0; i < m.planes.size(); ++i) {
      const PlanarRegionStats& p = m.planes[i];
      std::cout << std::setprecision(2) << "  plane " << i << "       std " << 1e3 * p.std_m
                << " mm (interior " << 1e3 * p.interior_std_m << " mm), rms to true plane "
                << 1e3 * p.rms_to_gt_plane_m << " mm at " << p.mean_depth_m << " m ("
                << p.estimated_pixels << "/" << p.pixels << " px)\n";
    }
    return 0;
  };
}

}  // namespace

ARMEYE_COMMAND("eval depth", "Score a depth map of the reference view against ground truth",
               SetupEvalDepth);

}  // namespace armeye::cli
