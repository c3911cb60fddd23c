// armeye sim render <scene.yaml> --out <scan>: render a scene's scan with ground truth.
#include <iomanip>
#include <iostream>
#include <memory>

#include "cmd_sim_common.hpp"
#include "command.hpp"

namespace armeye::cli {
namespace {

struct SimRenderCli {
  std::string scene;
  std::string out;
  bool json = false;
  bool no_noise = false;
  SimRenderSettings settings;
};

void SetupSimRender(CLI::App& app, Run& run) {
  auto opt = std::make_shared<SimRenderCli>();
  app.add_option("scene", opt->scene, "Scene file (YAML, docs/sim.md)")->required();
  app.add_option("--out", opt->out, "Scan folder to write (armeye-scan/1)")->required();
  app.add_flag("--json", opt->json, "Print one JSON object");
  app.add_flag("--no-noise", opt->no_noise, "Leave out the sensor noise");
  app.add_option("--threads", opt->settings.threads, "Render threads (0 = all cores)")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--force", opt->settings.force, "Replace an existing non-empty --out folder");
  app.add_option("--preview", opt->settings.preview_png,
                 "Also write a PNG of the reference view: image | depth | labels (half size)");
  app.footer(
      "Example: armeye sim render configs/scenes/door/paint-lever.yaml --out /tmp/paint-lever");
  run = [opt] {
    opt->settings.sensor_noise = !opt->no_noise;
    const nlohmann::json j = RenderSceneFileToFolder(opt->scene, opt->out, opt->settings);
    if (opt->json) {
      PrintJson(j);
      return 0;
    }
    std::cout << std::fixed << std::setprecision(1) << "rendered " << j["scene"].get<std::string>()
              << ": " << j["frames"].get<int>() << " frames " << j["width"].get<int>() << "x"
              << j["height"].get<int>() << ", " << j["primitives"].get<int>() << " primitives, "
              << j["ms_per_frame"].get<double>() << " ms/frame -> " << opt->out << "\n";
    return 0;
  };
}

}  // namespace

ARMEYE_COMMAND("sim render", "Render a scene file into a scan folder with ground truth",
               SetupSimRender);

}  // namespace armeye::cli
