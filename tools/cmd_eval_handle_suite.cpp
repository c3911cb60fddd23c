// armeye eval handle-suite <dir>: run the handle finder on every scan of a suite and print the
// table of thesis table 2.3 with the measured errors.
#include <algorithm>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <vector>

#include "armeye/io/scan_io.hpp"
#include "cmd_handle.hpp"
#include "command.hpp"

namespace armeye::cli {
namespace {

namespace fs = std::filesystem;

struct SuiteOptions {
  std::string dir;
  std::string out;
  bool json = false;
  double tolerance_mm = 2.0;
  double tolerance_deg = 2.0;
  HandleJob job;
};

struct Row {
  std::string scan;
  std::string error;  ///< non-empty when the scan could not be processed
  bool has_truth = false;
  HandleStatus status = HandleStatus::kEmptyInput;
  HandleErrors errors;
  double steps_ms = 0.0;
  int n_points = 0;
};

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

double Max(const std::vector<double>& v) {
  return v.empty() ? NAN : *std::max_element(v.begin(), v.end());
}

std::vector<fs::path> ScanFolders(const fs::path& dir) {
  if (!fs::is_directory(dir)) throw std::runtime_error(dir.string() + ": not a directory");
  std::vector<fs::path> scans;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_directory() && fs::exists(e.path() / "scan.yaml")) scans.push_back(e.path());
  std::sort(scans.begin(), scans.end());
  if (scans.empty())
    throw std::runtime_error(dir.string() + ": no scan folders (subfolders with scan.yaml)");
  return scans;
}

void SetupSuite(CLI::App& app, Run& run) {
  auto opt = std::make_shared<SuiteOptions>();
  app.add_option("dir", opt->dir, "Folder of scan folders (each with scan.yaml and gt/handle.json)")
      ->required();
  app.add_option("--out", opt->out, "Also write each scan's outputs to <out>/<scan folder>/");
  app.add_option("--tol-mm", opt->tolerance_mm, "Protrusion tolerance of L, F, S (default 2 mm)");
  app.add_option("--tol-deg", opt->tolerance_deg, "Misalignment tolerance of M (default 2 deg)");
  app.add_flag("--json", opt->json, "Print one JSON object");
  AddHandleJobOptions(app, &opt->job, false);
  app.footer(
      "Example: armeye eval handle-suite /tmp/door  (after armeye sim render-suite "
      "configs/scenes/door --out /tmp/door)\n"
      "Columns: error types of thesis table 2.2 (L larger, F front, S side, M misaligned), centre\n"
      "error, IoU, door normal error, time of steps 1-4. Exit 1 when a scan fails to load.");
  run = [opt] {
    HandleErrorOptions eo;
    eo.protrusion_tolerance_m = opt->tolerance_mm * 1e-3;
    eo.misalignment_tolerance_deg = opt->tolerance_deg;
    std::string why;
    if (!eo.IsValid(&why)) throw std::runtime_error("--tol-mm/--tol-deg: " + why);
    std::vector<Row> rows;
    for (const fs::path& path : ScanFolders(opt->dir)) {
      Row row;
      row.scan = path.filename().string();
      try {
        const Scan scan = ReadScan(path);
        const HandleRun hr = RunHandle(scan, path.string(), opt->job);
        if (!opt->out.empty()) WriteHandleOutputs(fs::path(opt->out) / row.scan, scan, hr);
        const HandleResult& r = hr.result;
        row.status = r.status;
        row.n_points = r.n_points;
        row.steps_ms = r.timings.door_ms + r.timings.mean_shift_ms + r.timings.components_ms +
                       r.timings.box_ms;
        row.has_truth = scan.gt.handle && scan.gt.handle->found;
        if (row.has_truth && r.found())
          row.errors = CompareHandleBoxes(scan.gt.handle->box, r.box, r.door_normal_base, eo);
      } catch (const std::exception& e) {
        row.error = e.what();
      }
      rows.push_back(row);
    }

    std::vector<double> centre, iou, normal, ms;
    int with_truth = 0, found = 0, failed = 0;
    int count_l = 0, count_f = 0, count_s = 0, count_m = 0;
    for (const Row& r : rows) {
      if (!r.error.empty()) {
        ++failed;
        continue;
      }
      ms.push_back(r.steps_ms);
      if (!r.has_truth) continue;
      ++with_truth;
      if (r.status != HandleStatus::kFound) continue;
      ++found;
      centre.push_back(r.errors.center_error_m * 1e3);
      iou.push_back(r.errors.iou);
      normal.push_back(r.errors.normal_error_deg);
      count_l += r.errors.larger;
      count_f += r.errors.front;
      count_s += r.errors.side;
      count_m += r.errors.misaligned;
    }
    const std::string depth =
        opt->job.gt_depth ? "ground truth" : "reconstructed (" + opt->job.depth_method + ")";
    if (opt->json) {
      nlohmann::json j;
      j["depth"] = depth;
      j["scans"] = nlohmann::json::array();
      for (const Row& r : rows) {
        nlohmann::json s = {{"scan", r.scan}};
        if (!r.error.empty()) {
          s["error"] = r.error;
        } else {
          s["status"] = ToString(r.status);
          s["has_truth"] = r.has_truth;
          s["n_points"] = r.n_points;
          s["steps_ms"] = r.steps_ms;
          if (r.has_truth && r.status == HandleStatus::kFound)
            s.update(HandleErrorsToJson(r.errors));
        }
        j["scans"].push_back(s);
      }
      j["summary"] = {
          {"scans", rows.size()},
          {"failed", failed},
          {"with_truth", with_truth},
          {"found", found},
          {"center_error_mm", {{"median", Median(centre)}, {"max", Max(centre)}}},
          {"iou",
           {{"median", Median(iou)},
            {"min", iou.empty() ? NAN : *std::min_element(iou.begin(), iou.end())}}},
          {"normal_error_deg", {{"median", Median(normal)}, {"max", Max(normal)}}},
          {"steps_ms", {{"median", Median(ms)}, {"max", Max(ms)}}},
          {"error_counts", {{"L", count_l}, {"F", count_f}, {"S", count_s}, {"M", count_m}}}};
      PrintJson(j);
      return failed ? 1 : 0;
    }
    std::size_t w = 4;
    for (const Row& r : rows) w = std::max(w, r.scan.size());
    std::cout << "Handle localization on " << opt->dir << " (" << depth << " depth)\n"
              << std::left << std::setw(static_cast<int>(w)) << "scan" << std::right
              << "  L F S M  centre mm     IoU  normal deg  steps ms  status\n";
    auto mark = [](bool b) { return b ? "x " : ". "; };
    for (const Row& r : rows) {
      std::cout << std::left << std::setw(static_cast<int>(w)) << r.scan << std::right << "  ";
      if (!r.error.empty()) {
        std::cout << "error: " << r.error << "\n";
        continue;
      }
      const bool scored = r.has_truth && r.status == HandleStatus::kFound;
      if (scored) {
        std::cout << mark(r.errors.larger) << mark(r.errors.front) << mark(r.errors.side)
                  << mark(r.errors.misaligned) << std::fixed << std::setprecision(1) << std::setw(9)
                  << r.errors.center_error_m * 1e3 << std::setprecision(3) << std::setw(8)
                  << r.errors.iou << std::setprecision(2) << std::setw(12)
                  << r.errors.normal_error_deg;
      } else {
        std::cout << "        " << std::setw(9) << "-" << std::setw(8) << "-" << std::setw(12)
                  << "-";
      }
      std::cout << std::fixed << std::setprecision(1) << std::setw(10) << r.steps_ms << "  "
                << ToString(r.status) << (r.has_truth ? "" : " (no truth)") << "\n";
    }
    std::cout << std::fixed << std::setprecision(1) << "found " << found << "/" << with_truth
              << "; centre error median " << Median(centre) << " mm, max " << Max(centre)
              << " mm; IoU median " << std::setprecision(3) << Median(iou) << "; normal error max "
              << std::setprecision(2) << Max(normal) << " deg; steps 1-4 median "
              << std::setprecision(1) << Median(ms) << " ms\n"
              << "error types: L " << count_l << ", F " << count_f << ", S " << count_s << ", M "
              << count_m << " of " << found << "\n";
    if (failed) std::cout << failed << " scan(s) failed\n";
    return failed ? 1 : 0;
  };
}

}  // namespace

ARMEYE_COMMAND("eval handle-suite",
               "Run the handle finder over a suite of scans and print thesis table 2.3",
               SetupSuite);

}  // namespace armeye::cli
