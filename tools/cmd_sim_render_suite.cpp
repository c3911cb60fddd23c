// armeye sim render-suite <dir> --out <dir>: render every scene file of a folder.
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>

#include "cmd_sim_common.hpp"
#include "command.hpp"

namespace armeye::cli {
namespace {

struct SimSuiteCli {
  std::string scenes;
  std::string out;
  bool json = false;
  bool no_noise = false;
  SimRenderSettings settings;
};

void SetupSimRenderSuite(CLI::App& app, Run& run) {
  auto opt = std::make_shared<SimSuiteCli>();
  app.add_option("scenes", opt->scenes, "Folder of scene files (*.yaml)")->required();
  app.add_option("--out", opt->out, "Folder to write one scan per scene into (<out>/<scene>/)")
      ->required();
  app.add_flag("--json", opt->json, "Print one JSON object");
  app.add_flag("--no-noise", opt->no_noise, "Leave out the sensor noise");
  app.add_option("--threads", opt->settings.threads, "Render threads (0 = all cores)")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--force", opt->settings.force, "Replace existing scan folders");
  app.footer("Example: armeye sim render-suite configs/scenes/door --out /tmp/door --force");
  run = [opt] {
    namespace fs = std::filesystem;
    std::error_code ec;
    if (!fs::is_directory(opt->scenes, ec))
      throw std::runtime_error(opt->scenes + ": not a folder of scene files");
    std::vector<fs::path> files;
    for (const fs::directory_entry& e : fs::directory_iterator(opt->scenes))
      if (e.is_regular_file() &&
          (e.path().extension() == ".yaml" || e.path().extension() == ".yml"))
        files.push_back(e.path());
    std::sort(files.begin(), files.end());
    if (files.empty()) throw std::runtime_error(opt->scenes + ": no *.yaml scene files");
    opt->settings.sensor_noise = !opt->no_noise;
    const auto t0 = std::chrono::steady_clock::now();
    nlohmann::json scenes = nlohmann::json::array();
    for (const fs::path& file : files) {
      const std::string name = sim::LoadSceneFile(file).name;
      const nlohmann::json j =
          RenderSceneFileToFolder(file, fs::path(opt->out) / name, opt->settings);
      if (!opt->json)
        std::cout << std::fixed << std::setprecision(1) << std::left << std::setw(36) << name
                  << j["frames"].get<int>() << " frames  " << j["ms_per_frame"].get<double>()
                  << " ms/frame\n";
      scenes.push_back(j);
    }
    const double total_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (opt->json) {
      PrintJson({{"scenes", scenes}, {"count", scenes.size()}, {"total_ms", total_ms}});
    } else {
      std::cout << scenes.size() << " scenes -> " << opt->out << " in " << std::setprecision(1)
                << total_ms / 1000.0 << " s\n";
    }
    return 0;
  };
}

}  // namespace

ARMEYE_COMMAND("sim render-suite", "Render every scene file of a folder into <out>/<scene>/",
               SetupSimRenderSuite);

}  // namespace armeye::cli
