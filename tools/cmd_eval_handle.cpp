// armeye eval handle <gt handle.json> <handle.json>: score a handle box against the true one.
#include <iomanip>
#include <iostream>
#include <memory>

#include "armeye/io/json.hpp"
#include "cmd_handle.hpp"
#include "command.hpp"

namespace armeye::cli {
namespace {

struct EvalHandleOptions {
  std::string truth;
  std::string estimate;
  double tolerance_mm = 2.0;
  double tolerance_deg = 2.0;
  bool json = false;
};

// The estimate's door normal: door_normal_base when the file has it, else its third axis.
Eigen::Vector3d DoorNormal(const nlohmann::json& j, const HandleTruth& h, const std::string& path) {
  if (!j.contains("door_normal_base")) return h.box.axes.row(2).transpose();
  const auto& a = j.at("door_normal_base");
  if (!a.is_array() || a.size() != 3 || !a[0].is_number() || !a[1].is_number() || !a[2].is_number())
    throw std::runtime_error(path + ": door_normal_base: expected 3 numbers");
  const Eigen::Vector3d n(a[0].get<double>(), a[1].get<double>(), a[2].get<double>());
  if (!(n.norm() > 0.5)) throw std::runtime_error(path + ": door_normal_base: not a unit vector");
  return n.normalized();
}

void SetupEvalHandle(CLI::App& app, Run& run) {
  auto opt = std::make_shared<EvalHandleOptions>();
  app.add_option("truth", opt->truth, "True handle box (gt/handle.json)")->required();
  app.add_option("estimate", opt->estimate, "Finder output (handle.json)")->required();
  app.add_option("--tol-mm", opt->tolerance_mm,
                 "Protrusion beyond which L, F and S count (default 2 mm)");
  app.add_option("--tol-deg", opt->tolerance_deg, "Normal error beyond which M counts (default 2)");
  app.add_flag("--json", opt->json, "Print one JSON object");
  app.footer(
      "Example: armeye eval handle /tmp/door/paint-lever/gt/handle.json "
      "/tmp/handle/paint-lever/handle.json\n"
      "Error types (thesis table 2.2): L box larger than the handle, F handle protrudes through\n"
      "the front of the box, S through a side, M box misaligned with the door plane.");
  run = [opt] {
    const HandleTruth truth = ReadHandleJson(opt->truth);
    const nlohmann::json est_json = ReadJsonFile(opt->estimate);
    HandleTruth est;
    try {
      est = HandleFromJson(est_json);
    } catch (const std::exception& e) {
      throw std::runtime_error(opt->estimate + ": " + e.what());
    }
    nlohmann::json j = {{"truth_found", truth.found}, {"found", est.found}};
    if (est_json.contains("status")) j["status"] = est_json["status"];
    if (truth.found && est.found) {
      HandleErrorOptions eo;
      eo.protrusion_tolerance_m = opt->tolerance_mm * 1e-3;
      eo.misalignment_tolerance_deg = opt->tolerance_deg;
      const HandleErrors e =
          CompareHandleBoxes(truth.box, est.box, DoorNormal(est_json, est, opt->estimate), eo);
      j.update(HandleErrorsToJson(e));
    }
    if (opt->json) {
      PrintJson(j);
      return 0;
    }
    if (!truth.found || !est.found) {
      std::cout << (truth.found ? "missed: the handle was not found"
                    : est.found ? "false alarm: there is no handle in the truth"
                                : "correct: no handle, none found")
                << "\n";
      return 0;
    }
    const auto se = j["size_error_mm"];
    std::cout << std::fixed << std::setprecision(1) << "centre error  "
              << j["center_error_mm"].get<double>() << " mm\n"
              << "size error    " << se[0].get<double>() << " / " << se[1].get<double>() << " / "
              << se[2].get<double>() << " mm (long, second, normal; estimate - truth)\n"
              << std::setprecision(3) << "IoU           " << j["iou"].get<double>() << "\n"
              << std::setprecision(2) << "normal error  " << j["normal_error_deg"].get<double>()
              << " deg\n"
              << std::setprecision(1) << "protrusion    front "
              << j["front_protrusion_mm"].get<double>() << " mm, side "
              << j["side_protrusion_mm"].get<double>() << " mm; excess "
              << j["excess_mm"].get<double>() << " mm\n"
              << "error types   "
              << (j["types"].get<std::string>().empty() ? "none" : j["types"].get<std::string>())
              << "\n";
    return 0;
  };
}

}  // namespace

ARMEYE_COMMAND("eval handle",
               "Score a handle box: centre, size, IoU, door normal, thesis error types L F S M",
               SetupEvalHandle);

}  // namespace armeye::cli
