// armeye learn --scans <dir> --out params.yaml: omega = {T, nu} of the segmentation energy from
// labelled scans (thesis 3.6).
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>

#include <yaml-cpp/yaml.h>

#include "armeye/io/scan_io.hpp"
#include "armeye/perception/depth.hpp"
#include "armeye/perception/segment.hpp"
#include "armeye/perception/segment_learn.hpp"
#include "command.hpp"
#include "segment_params_file.hpp"

namespace armeye::cli {
namespace {

namespace fs = std::filesystem;

struct LearnCliOptions {
  std::string scans;
  std::string out;
  std::string split = "train";
  std::string depth = "reconstruct";
  std::string params;
  double T0 = 1.0, nu0 = 1.0;
  int rounds = LearnOptions{}.max_rounds;
  double step = LearnOptions{}.step_log10;
  double margin = LearnOptions{}.margin_fraction;
  bool json = false;
};

void SetupLearn(CLI::App& app, Run& run) {
  auto opt = std::make_shared<LearnCliOptions>();
  app.add_option("--scans", opt->scans, "Folder of labelled scans (e.g. the tabletop suite)")
      ->required();
  app.add_option("--out", opt->out, "params.yaml to write")->required();
  app.add_option("--split", opt->split, "train (even positions, default), test (odd) or all")
      ->check(CLI::IsMember({"all", "train", "test"}));
  app.add_option("--depth", opt->depth, "reconstruct (default) or gt")
      ->check(CLI::IsMember({"reconstruct", "gt"}));
  app.add_option("--params", opt->params, "Base parameters (all but T and nu are kept)");
  app.add_option("--T0", opt->T0, "Start value of T (thesis: 1)");
  app.add_option("--nu0", opt->nu0, "Start value of nu (thesis: 1)");
  app.add_option("--rounds", opt->rounds, "Most learning rounds");
  app.add_option("--step", opt->step, "First pattern-search step (log10 units)");
  app.add_option("--margin", opt->margin,
                 "A cut within this share of the band's pixels of the truth counts as right");
  app.add_flag("--json", opt->json, "Print one JSON object");
  app.footer(
      "Example: armeye learn --scans /tmp/tabletop --out configs/segment_params.yaml\n"
      "The split is by position in name order, the same as armeye eval segment --suite --split.");
  run = [opt] {
    SegmentParams params = ReadSegmentParamsFile(opt->params);
    std::vector<fs::path> all;
    for (const auto& e : fs::directory_iterator(opt->scans)) {
      if (e.is_directory() && fs::exists(e.path() / "scan.yaml")) all.push_back(e.path());
    }
    std::sort(all.begin(), all.end());
    std::vector<LearnSample> samples;
    int scans_used = 0;
    for (std::size_t i = 0; i < all.size(); ++i) {
      if (opt->split != "all" && (opt->split == "train") != (i % 2 == 0)) continue;
      const Scan scan = ReadScan(all[i]);
      if (scan.gt.labels.empty()) throw std::runtime_error(all[i].string() + ": no gt labels");
      SegmentInput in;
      in.image = scan.ReferenceAppearance();
      in.camera = scan.camera;
      in.T_base_camera = scan.ref().T_base_camera;
      if (opt->depth == "gt") {
        in.depth_m = scan.ref().gt_depth_m;
        if (in.depth_m.empty()) throw std::runtime_error(all[i].string() + ": no gt depth");
      } else {
        const DepthResult d = ReconstructDepth(scan);
        in.depth_m = d.depth_m;
        in.confidence = d.confidence;
        in.camera = d.camera;
      }
      ScenePreparation prep = PrepareScene(in, params);
      ++scans_used;
      for (ObjectProblem& p : prep.objects) {
        // The true object this seed lies on (most seed pixels); seeds on no object are skipped.
        std::map<int, int> votes;
        const cv::Mat gt = scan.gt.labels(p.roi);
        for (int y = 0; y < p.hard.rows; ++y) {
          for (int x = 0; x < p.hard.cols; ++x) {
            if (p.hard.at<std::uint8_t>(y, x) == 1) ++votes[gt.at<std::uint16_t>(y, x)];
          }
        }
        int best = 0, n = 0;
        for (const auto& [id, c] : votes) {
          if (id != 0 && c > n) {
            best = id;
            n = c;
          }
        }
        if (best == 0) continue;
        samples.push_back({std::move(p), gt == best});
      }
    }
    if (samples.empty())
      throw std::runtime_error(opt->scans + ": no seed lies on a labelled object");
    LearnOptions lo;
    lo.T0 = opt->T0;
    lo.nu0 = opt->nu0;
    lo.max_rounds = opt->rounds;
    lo.step_log10 = opt->step;
    lo.min_step_log10 = std::min(lo.min_step_log10, opt->step);
    lo.margin_fraction = opt->margin;
    const LearnResult r = LearnEnergyParams(samples, lo);
    params.T = r.T;
    params.nu = r.nu;
    {
      std::ofstream f(opt->out);
      if (!f) throw std::runtime_error(opt->out + ": cannot write");
      f << "# armeye segmentation parameters (armeye learn --scans " << opt->scans << " --split "
        << opt->split << " --depth " << opt->depth << ")\n"
        << "# T and nu learned (thesis 3.6) from " << samples.size() << " objects in " << scans_used
        << " scans; the rest are the defaults they were learned with.\n";
      f << std::setprecision(8);
      for (const auto& [k, v] : SegmentParamsToKeyValues(params)) f << k << ": " << v << "\n";
      if (!f) throw std::runtime_error(opt->out + ": write failed");
    }
    nlohmann::json rounds = nlohmann::json::array();
    for (const LearnRound& lr : r.rounds) {
      rounds.push_back({{"T", lr.T},
                        {"nu", lr.nu},
                        {"wrong", lr.wrong},
                        {"mean_error", lr.mean_error},
                        {"constraints", lr.constraints},
                        {"objective", lr.objective}});
    }
    const nlohmann::json j = {
        {"scans", scans_used},      {"objects", samples.size()}, {"T", r.T},       {"nu", r.nu},
        {"converged", r.converged}, {"rounds", rounds},          {"out", opt->out}};
    if (opt->json) {
      PrintJson(j);
      return 0;
    }
    std::cout << "round        T           nu   wrong  mean error  constraints\n";
    for (std::size_t k = 0; k < r.rounds.size(); ++k) {
      const LearnRound& lr = r.rounds[k];
      std::cout << std::setw(5) << k + 1 << std::scientific << std::setprecision(3) << std::setw(12)
                << lr.T << std::setw(12) << lr.nu << std::fixed << std::setw(7) << lr.wrong
                << std::setw(12) << std::setprecision(4) << lr.mean_error << std::setw(13)
                << lr.constraints << "\n";
    }
    std::cout << "learned  T = " << std::scientific << r.T << ", nu = " << r.nu
              << (r.converged ? "" : " (round limit)") << "\nwrote    " << opt->out << "\n";
    return 0;
  };
}

}  // namespace

ARMEYE_COMMAND("learn", "Learn the segmentation energy's T and nu from labelled scans (3.6)",
               SetupLearn);

}  // namespace armeye::cli
