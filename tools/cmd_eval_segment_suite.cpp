// armeye eval segment-suite <dir> --seeds innermost: the one-click methods on every labelled scan
// of a suite, once per true object, seeded at the object's innermost pixel (the maximum of the
// distance transform inside its ground-truth label); prints thesis tables 4.2 and 4.3.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "armeye/io/image_io.hpp"
#include "armeye/io/scan_io.hpp"
#include "armeye/perception/depth.hpp"
#include "armeye/perception/segment_eval.hpp"
#include "armeye/perception/segment_oneclick.hpp"
#include "command.hpp"
#include "segment_params_file.hpp"
#include "suite_depth_cache.hpp"

namespace armeye::cli {
namespace {

namespace fs = std::filesystem;

struct SuiteOptions {
  std::string suite;
  std::string seeds = "innermost";
  std::string methods = "ch4,ch3,bk2010";
  std::string depth = "reconstruct";
  std::string split = "all";
  std::string params;
  std::string oneclick_params;
  std::string only;
  std::string depth_cache;
  std::vector<std::string> ch4_set;  // name=value overrides of OneClickOptions
  bool json = false;
};

// --ch4-set name=value: one key of oneclick_params.yaml (SetOneClickOption), over the file's.
void ApplyOneClickSetting(const std::string& kv, OneClickOptions* o) {
  std::string key, error;
  const double v = ParseKeyValue("eval segment-suite: --ch4-set", kv, &key);
  if (!SetOneClickOption(o, key, v, &error))
    throw std::runtime_error("eval segment-suite: --ch4-set: " + error +
                             " (configs/oneclick_params.yaml lists the keys)");
}

struct Series {
  std::vector<double> v;
  void Add(double x) { v.push_back(x); }
  double Mean() const {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? 0.0 : s / static_cast<double>(v.size());
  }
  double Sd() const {
    const double m = Mean();
    double s = 0;
    for (double x : v) s += (x - m) * (x - m);
    return v.size() < 2 ? 0.0 : std::sqrt(s / static_cast<double>(v.size() - 1));
  }
  double Min() const { return v.empty() ? 0.0 : *std::min_element(v.begin(), v.end()); }
  nlohmann::json Json() const { return {{"mean", Mean()}, {"sd", Sd()}, {"min", Min()}}; }
};

// Per method: every object counts; an empty result scores 0 (as the thesis' collapsed objects).
struct MethodSeries {
  Series f1, precision, recall, mean_b, max_b, seconds;
  std::map<std::string, Series> stage_seconds;  // stage -> seconds per object
  int collapses = 0, growths = 0, failed = 0, below_half = 0;
};

cv::Point InnermostPixel(const cv::Mat& truth) {
  cv::Mat padded;
  cv::copyMakeBorder(truth, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::Mat dist;
  cv::distanceTransform(padded, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  cv::Point at;
  cv::minMaxLoc(dist, nullptr, nullptr, nullptr, &at);
  return {at.x - 1, at.y - 1};
}

std::vector<std::string> SplitList(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

int RunSuite(const SuiteOptions& opt) {
  if (opt.seeds != "innermost") {
    throw std::runtime_error("eval segment-suite: --seeds " + opt.seeds +
                             ": only 'innermost' is supported");
  }
  std::vector<OneClickMethod> methods;
  for (const std::string& m : SplitList(opt.methods)) {
    OneClickMethod mm;
    if (!ParseOneClickMethod(m, &mm)) {
      throw std::runtime_error("eval segment-suite: --methods: unknown method '" + m + "'");
    }
    methods.push_back(mm);
  }
  if (methods.empty()) throw std::runtime_error("eval segment-suite: --methods is empty");
  {
    // Check the overrides before any output.
    OneClickOptions check = ReadOneClickOptionsFile(opt.oneclick_params);
    for (const std::string& kv : opt.ch4_set) ApplyOneClickSetting(kv, &check);
    std::string bad;
    if (!check.IsValid(&bad)) throw std::runtime_error("eval segment-suite: --ch4-set: " + bad);
  }
  const SegmentParams ch3 = ReadSegmentParamsFile(opt.params);
  const OneClickOptions from_file = ReadOneClickOptionsFile(opt.oneclick_params);
  std::vector<fs::path> scans;
  for (const auto& e : fs::directory_iterator(opt.suite)) {
    if (e.is_directory() && fs::exists(e.path() / "scan.yaml")) scans.push_back(e.path());
  }
  std::sort(scans.begin(), scans.end());
  {
    std::vector<fs::path> kept;
    for (std::size_t i = 0; i < scans.size(); ++i) {
      const bool in_split = opt.split == "all" || (opt.split == "train") == (i % 2 == 0);
      const std::vector<std::string> only = SplitList(opt.only);
      const bool named = only.empty() || std::find(only.begin(), only.end(),
                                                   scans[i].filename().string()) != only.end();
      if (in_split && named) kept.push_back(scans[i]);
    }
    scans.swap(kept);
  }
  if (scans.empty())
    throw std::runtime_error(opt.suite + ": no scan folders (with scan.yaml) found");
  if (!opt.depth_cache.empty() && opt.depth != "gt") fs::create_directories(opt.depth_cache);
  std::vector<MethodSeries> stats(methods.size());
  nlohmann::json objects = nlohmann::json::array();
  if (!opt.json) {
    std::cout << std::left << std::setw(18) << "scan" << std::right << std::setw(4) << "obj"
              << std::setw(11) << "seed";
    for (OneClickMethod m : methods) {
      std::cout << std::setw(8) << (std::string(OneClickMethodName(m)) + " F1") << std::setw(7)
                << "P" << std::setw(7) << "R" << std::setw(7) << "s";
    }
    std::cout << "\n";
  }
  for (const fs::path& dir : scans) {
    const Scan scan = ReadScan(dir);
    if (scan.gt.labels.empty()) throw std::runtime_error(dir.string() + ": no ground-truth labels");
    SegmentInput in;
    in.image = scan.ReferenceAppearance();
    in.camera = scan.camera;
    in.T_base_camera = scan.ref().T_base_camera;
    if (opt.depth == "gt") {
      in.depth_m = scan.ref().gt_depth_m;
      if (in.depth_m.empty()) throw std::runtime_error(dir.string() + ": no reference gt depth");
    } else {
      const SuiteDepth d = SuiteReconstructedDepth(scan, dir.filename().string(), opt.depth_cache);
      in.depth_m = d.depth_m;
      in.confidence = d.confidence;  // ch3's seed_min_confidence; cropped into every window
      in.camera = d.camera;
    }
    double max_id = 0;
    cv::minMaxLoc(scan.gt.labels, nullptr, &max_id);
    for (int id = 1; id <= static_cast<int>(max_id); ++id) {
      const cv::Mat truth_mask = scan.gt.labels == id;
      if (cv::countNonZero(truth_mask) == 0) continue;
      const cv::Point seed = InnermostPixel(truth_mask);
      cv::Mat truth(truth_mask.size(), CV_16U, cv::Scalar(0));
      truth.setTo(1, truth_mask);
      nlohmann::json row = {{"scan", dir.filename().string()},
                            {"object", id},
                            {"truth_pixels", cv::countNonZero(truth_mask)},
                            {"seed_px", {seed.x, seed.y}}};
      if (!opt.json) {
        std::cout << std::left << std::setw(18) << dir.filename().string() << std::right
                  << std::setw(4) << id << std::setw(11)
                  << (std::to_string(seed.x) + "," + std::to_string(seed.y));
      }
      for (std::size_t mi = 0; mi < methods.size(); ++mi) {
        OneClickOptions oc = from_file;
        oc.method = methods[mi];
        oc.ch3 = ch3;
        for (const std::string& kv : opt.ch4_set) ApplyOneClickSetting(kv, &oc);
        OneClickResult r;
        std::string error;
        try {
          r = SegmentAtPixel(in, seed.x, seed.y, oc);
        } catch (const std::invalid_argument& e) {
          error = e.what();  // e.g. no depth at the innermost pixel: scored as a miss
          r.mask = cv::Mat(truth.size(), CV_8U, cv::Scalar(0));
        }
        cv::Mat pred(truth.size(), CV_16U, cv::Scalar(0));
        pred.setTo(1, r.mask);
        const SegmentationScore s = EvaluateSegmentation(truth, pred);
        const ObjectScore& o = s.objects.at(0);
        const bool hit = o.predicted_id != 0;
        MethodSeries& st = stats[mi];
        st.f1.Add(hit ? o.f1 : 0.0);
        st.precision.Add(hit ? o.precision : 0.0);
        st.recall.Add(hit ? o.recall : 0.0);
        if (hit) {
          st.mean_b.Add(o.mean_boundary_px);
          st.max_b.Add(o.max_boundary_px);
        }
        st.seconds.Add(r.total_seconds);
        nlohmann::json stages = nlohmann::json::object();
        for (const auto& [stage, sec] : r.timings_s) {
          stages[stage] = sec;
          st.stage_seconds[stage].Add(sec);
        }
        st.collapses += r.collapse_detected;
        st.growths += r.growth_detected;
        st.failed += r.outcome == OneClickOutcome::kFailed || !error.empty();
        st.below_half += (hit ? o.f1 : 0.0) < 0.5;
        nlohmann::json mj = {{"f1", hit ? o.f1 : 0.0},
                             {"precision", hit ? o.precision : 0.0},
                             {"recall", hit ? o.recall : 0.0},
                             {"mean_boundary_px", o.mean_boundary_px},
                             {"max_boundary_px", o.max_boundary_px},
                             {"pixels", r.pixels},
                             {"iterations", r.history.size()},
                             {"outcome", error.empty() ? OneClickOutcomeName(r.outcome) : "error"},
                             {"seconds", r.total_seconds},
                             {"stage_seconds", stages}};
        if (!error.empty()) mj["error"] = error;
        nlohmann::json history_px = nlohmann::json::array();
        for (const OneClickIteration& h : r.history) history_px.push_back(h.object_px);
        mj["history_px"] = history_px;  // object pixels after every iteration
        row[OneClickMethodName(methods[mi])] = mj;
        if (!opt.json) {
          std::cout << std::fixed << std::setprecision(3) << std::setw(8) << mj["f1"].get<double>()
                    << std::setw(7) << mj["precision"].get<double>() << std::setw(7)
                    << mj["recall"].get<double>() << std::setw(7) << std::setprecision(2)
                    << r.total_seconds;
        }
      }
      if (!opt.json) std::cout << "\n";
      objects.push_back(row);
    }
  }
  nlohmann::json summary = nlohmann::json::object();
  for (std::size_t mi = 0; mi < methods.size(); ++mi) {
    const MethodSeries& st = stats[mi];
    nlohmann::json stages = nlohmann::json::object();
    for (const auto& [stage, ser] : st.stage_seconds) stages[stage] = ser.Mean();
    summary[OneClickMethodName(methods[mi])] = {{"objects", st.f1.v.size()},
                                                {"f1", st.f1.Json()},
                                                {"precision", st.precision.Json()},
                                                {"recall", st.recall.Json()},
                                                {"mean_boundary_px", st.mean_b.Json()},
                                                {"max_boundary_px", st.max_b.Json()},
                                                {"seconds_per_object", st.seconds.Json()},
                                                {"stage_seconds_mean", stages},
                                                {"below_f1_0_5", st.below_half},
                                                {"collapses_detected", st.collapses},
                                                {"growth_detected", st.growths},
                                                {"failed", st.failed}};
  }
  if (opt.json) {
    PrintJson({{"suite", opt.suite},
               {"seeds", opt.seeds},
               {"depth", opt.depth},
               {"split", opt.split},
               {"objects", objects},
               {"methods", summary}});
    return 0;
  }
  auto label = [](OneClickMethod m) {
    switch (m) {
      case OneClickMethod::kChapter4:
        return std::string("armeye chapter 4 (one click)");
      case OneClickMethod::kChapter3:
        return std::string("armeye chapter 3");
      case OneClickMethod::kBk2010:
        return std::string("Bjorkman-Kragic 2010");
    }
    return std::string();
  };
  std::cout << "\nTable 4.2: F1, precision, recall" << std::string(32, ' ')
            << "| Table 4.3: distance to the true boundary (px)\n"
            << std::left << std::setw(30) << "method" << std::right << std::setw(7) << "F1"
            << std::setw(7) << "sd" << std::setw(7) << "prec" << std::setw(7) << "sd"
            << std::setw(7) << "recall" << std::setw(7) << "sd"
            << " |" << std::setw(7) << "mean" << std::setw(7) << "sd" << std::setw(7) << "max"
            << std::setw(7) << "sd"
            << "\n";
  for (std::size_t mi = 0; mi < methods.size(); ++mi) {
    const MethodSeries& st = stats[mi];
    std::cout << std::left << std::setw(30) << label(methods[mi]) << std::right << std::fixed
              << std::setprecision(3) << std::setw(7) << st.f1.Mean() << std::setw(7) << st.f1.Sd()
              << std::setw(7) << st.precision.Mean() << std::setw(7) << st.precision.Sd()
              << std::setw(7) << st.recall.Mean() << std::setw(7) << st.recall.Sd() << " |"
              << std::setprecision(2) << std::setw(7) << st.mean_b.Mean() << std::setw(7)
              << st.mean_b.Sd() << std::setw(7) << st.max_b.Mean() << std::setw(7) << st.max_b.Sd()
              << "\n";
  }
  std::cout << std::left << std::setw(30) << "thesis: improved method" << std::right
            << "  0.910  0.155  0.938  0.158  0.892  0.167 |   7.08  18.14  25.27  40.55\n"
            << std::left << std::setw(30) << "thesis: Bjorkman-Kragic" << std::right
            << "  0.837  0.167  0.856  0.234  0.875  0.130 |  13.97  19.54  46.75  51.13\n\n";
  for (std::size_t mi = 0; mi < methods.size(); ++mi) {
    const MethodSeries& st = stats[mi];
    std::cout << std::left << std::setw(8) << OneClickMethodName(methods[mi]) << std::right
              << std::fixed << std::setprecision(3) << st.f1.v.size() << " objects, min F1 "
              << st.f1.Min() << ", below 0.5: " << st.below_half << ", collapses " << st.collapses
              << ", growth " << st.growths << ", failed " << st.failed << ", time per object "
              << st.seconds.Mean() << " s (max "
              << *std::max_element(st.seconds.v.begin(), st.seconds.v.end()) << ")\n";
    std::cout << "        mean s per object by stage:";
    for (const auto& [stage, ser] : st.stage_seconds) {
      std::cout << " " << stage << " " << std::setprecision(3) << ser.Mean();
    }
    std::cout << "\n";
  }
  return 0;
}

void SetupEvalSegmentSuite(CLI::App& app, Run& run) {
  auto opt = std::make_shared<SuiteOptions>();
  app.add_option("suite", opt->suite, "Folder of labelled scans (armeye sim render-suite)")
      ->required();
  app.add_option("--seeds", opt->seeds, "Seed rule: innermost (max distance transform in gt)");
  app.add_option("--methods", opt->methods, "Comma list of ch4, ch3, bk2010 (default: all)");
  app.add_option("--depth", opt->depth, "reconstruct (default, fast) or gt")
      ->check(CLI::IsMember({"reconstruct", "gt"}));
  app.add_option("--split", opt->split, "all, train (even positions) or test (odd)")
      ->check(CLI::IsMember({"all", "train", "test"}));
  app.add_option("--params", opt->params, "params.yaml of the chapter-3 energy");
  app.add_option("--only", opt->only, "Only the scans with these folder names (comma list)");
  app.add_option("--oneclick-params", opt->oneclick_params,
                 "oneclick_params.yaml of ch4 and bk2010 (default: the built-in defaults)");
  app.add_option("--ch4-set", opt->ch4_set,
                 "key=value: override one key of oneclick_params.yaml (repeatable; tune on --split "
                 "train)");
  app.add_option("--depth-cache", opt->depth_cache,
                 "--depth reconstruct: folder of reconstructed depth and confidence (<scan>.f32, "
                 "<scan>.conf.f32; the format of `eval segment --depth-cache`), written when "
                 "missing, read when present (delete it when the depth code changes)");
  app.add_flag("--json", opt->json, "Print one JSON object");
  app.footer(
      "Every object is segmented once per method from one click at its innermost pixel; an empty "
      "result scores F1 = 0.\n"
      "Example: armeye sim render-suite configs/scenes/tabletop --out /tmp/table && armeye eval "
      "segment-suite /tmp/table --seeds innermost");
  run = [opt] { return RunSuite(*opt); };
}

}  // namespace

ARMEYE_COMMAND("eval segment-suite",
               "One-click segmentation of every object of a suite (thesis tables 4.2, 4.3)",
               SetupEvalSegmentSuite);

}  // namespace armeye::cli
