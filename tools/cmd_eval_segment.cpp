// armeye eval segment <gt labels.png> <labels.png>: scores of one segmentation (thesis 3.7);
// armeye eval segment --suite <dir>: segments every labelled scan and prints tables 3.6 / 3.7,
// optionally beside OpenCV's grabCut (appearance only) started from the same seeds.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>

#include <yaml-cpp/yaml.h>
#include <opencv2/imgproc.hpp>

#include "armeye/io/image_io.hpp"
#include "armeye/io/scan_io.hpp"
#include "armeye/perception/depth.hpp"
#include "armeye/perception/segment.hpp"
#include "armeye/perception/segment_eval.hpp"
#include "command.hpp"
#include "segment_params_file.hpp"
#include "suite_depth_cache.hpp"

namespace armeye::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct EvalSegmentOptions {
  std::string truth;
  std::string predicted;
  std::string suite;
  std::string split = "all";
  std::string depth = "reconstruct";
  std::string params;
  SegmentOverrides overrides;
  std::string depth_cache;
  std::string save_labels;  ///< suite mode: <scan>.labels.png and <scan>.seeds.png written here
  bool grabcut = false;
  bool json = false;
};

nlohmann::json ScoreJson(const SegmentationScore& s) {
  nlohmann::json objects = nlohmann::json::array();
  for (const ObjectScore& o : s.objects) {
    objects.push_back({{"truth_id", o.truth_id},
                       {"predicted_id", o.predicted_id},
                       {"truth_pixels", o.truth_pixels},
                       {"predicted_pixels", o.predicted_pixels},
                       {"precision", o.precision},
                       {"recall", o.recall},
                       {"f1", o.f1},
                       {"mean_boundary_px", o.mean_boundary_px},
                       {"max_boundary_px", o.max_boundary_px}});
  }
  return {{"objects", objects},
          {"detection",
           {{"true_positives", s.true_positives},
            {"false_positives", s.false_positives},
            {"false_negatives", s.false_negatives},
            {"precision", s.detection_precision},
            {"recall", s.detection_recall}}},
          {"mean_precision", s.mean_precision},
          {"mean_recall", s.mean_recall},
          {"mean_f1", s.mean_f1},
          {"mean_boundary_px", s.mean_boundary_px},
          {"mean_max_boundary_px", s.mean_max_boundary_px}};
}

// Per-sample statistics for the tables: mean and standard deviation.
struct Stat {
  std::vector<double> v;
  void Add(double x) { v.push_back(x); }
  double Mean() const {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? 0 : s / v.size();
  }
  double Sd() const {
    const double m = Mean();
    double s = 0;
    for (double x : v) s += (x - m) * (x - m);
    return v.size() < 2 ? 0 : std::sqrt(s / (v.size() - 1));
  }
};

struct MethodStats {
  Stat f1, precision, recall, mean_b, max_b, seconds;
  int tp = 0, fp = 0, fn = 0;
  void Add(const SegmentationScore& s) {
    for (const ObjectScore& o : s.objects) {
      if (!o.predicted_id) continue;
      f1.Add(o.f1);
      precision.Add(o.precision);
      recall.Add(o.recall);
      mean_b.Add(o.mean_boundary_px);
      max_b.Add(o.max_boundary_px);
    }
    tp += s.true_positives;
    fp += s.false_positives;
    fn += s.false_negatives;
  }
  nlohmann::json Json() const {
    auto ms = [](const Stat& s) { return nlohmann::json{{"mean", s.Mean()}, {"sd", s.Sd()}}; };
    return {{"objects_scored", f1.v.size()},
            {"f1", ms(f1)},
            {"precision", ms(precision)},
            {"recall", ms(recall)},
            {"mean_boundary_px", ms(mean_b)},
            {"max_boundary_px", ms(max_b)},
            {"detection",
             {{"true_positives", tp},
              {"false_positives", fp},
              {"false_negatives", fn},
              {"precision", tp + fp ? static_cast<double>(tp) / (tp + fp) : 0.0},
              {"recall", tp + fn ? static_cast<double>(tp) / (tp + fn) : 0.0}}},
            {"seconds_per_scan", ms(seconds)}};
  }
};

// OpenCV's grabCut (colour GMMs, no geometry) started from our seeds: per object, this seed is
// sure foreground, the background seed and other seeds sure background, the band probable
// foreground; run on the object's window (5 iterations).
cv::Mat GrabCutLabels(const cv::Mat& image, const SeedResult& seeds, int window_px) {
  cv::Mat bgr;
  if (image.channels() == 1) {
    cv::cvtColor(image, bgr, cv::COLOR_GRAY2BGR);
  } else {
    bgr = image;
  }
  cv::Mat labels(image.size(), CV_16U, cv::Scalar(0));
  const cv::Rect all(0, 0, image.cols, image.rows);
  for (int id = 1; id <= seeds.objects; ++id) {
    const cv::Rect b = cv::boundingRect(seeds.seeds == id);
    const cv::Rect win = cv::Rect(b.x - window_px, b.y - window_px, b.width + 2 * window_px,
                                  b.height + 2 * window_px) &
                         all;
    const cv::Mat s = seeds.seeds(win);
    cv::Mat mask(win.size(), CV_8U, cv::Scalar(cv::GC_PR_FGD));
    mask.setTo(cv::GC_BGD, s != 0);
    mask.setTo(cv::GC_FGD, s == id);
    cv::Mat bgd, fgd;
    try {
      cv::grabCut(bgr(win), mask, cv::Rect(), bgd, fgd, 5, cv::GC_INIT_WITH_MASK);
    } catch (const cv::Exception&) {
      continue;  // too few samples on one side
    }
    cv::Mat fg = (mask == cv::GC_FGD) | (mask == cv::GC_PR_FGD);
    labels(win).setTo(id, fg & (labels(win) == 0));
  }
  return labels;
}

std::vector<fs::path> SuiteScans(const std::string& dir, const std::string& split) {
  std::vector<fs::path> scans;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.is_directory() && fs::exists(e.path() / "scan.yaml")) scans.push_back(e.path());
  }
  std::sort(scans.begin(), scans.end());
  std::vector<fs::path> out;
  for (std::size_t i = 0; i < scans.size(); ++i) {
    // Training half = even positions in name order, test half = odd (every category in both).
    if (split == "all" || (split == "train") == (i % 2 == 0)) out.push_back(scans[i]);
  }
  if (out.empty()) throw std::runtime_error(dir + ": no scan folders (with scan.yaml) found");
  return out;
}

int RunSuite(const EvalSegmentOptions& opt) {
  const SegmentParams params = ReadSegmentParams(opt.params, opt.overrides);
  if (!opt.depth_cache.empty()) fs::create_directories(opt.depth_cache);
  if (!opt.save_labels.empty()) fs::create_directories(opt.save_labels);
  MethodStats ours, grab;
  nlohmann::json per_scan = nlohmann::json::array();
  for (const fs::path& dir : SuiteScans(opt.suite, opt.split)) {
    const Scan scan = ReadScan(dir);
    if (scan.gt.labels.empty()) throw std::runtime_error(dir.string() + ": no ground-truth labels");
    SegmentInput in;
    in.image = scan.ReferenceAppearance();
    in.camera = scan.camera;
    in.T_base_camera = scan.ref().T_base_camera;
    double depth_s = 0;
    if (opt.depth == "gt") {
      in.depth_m = scan.ref().gt_depth_m;
      if (in.depth_m.empty()) throw std::runtime_error(dir.string() + ": no reference gt depth");
    } else {
      const SuiteDepth d = SuiteReconstructedDepth(scan, dir.filename().string(), opt.depth_cache);
      depth_s = d.reconstruct_s;
      in.depth_m = d.depth_m;
      in.confidence = d.confidence;
      in.camera = d.camera;
    }
    const SegmentResult r = Segment(in, params);
    const SegmentationScore s = EvaluateSegmentation(scan.gt.labels, r.labels);
    if (!opt.save_labels.empty()) {
      const fs::path base = fs::path(opt.save_labels) / dir.filename();
      WriteImage(base.string() + ".labels.png", r.labels);
      WriteImage(base.string() + ".seeds.png", r.seeds.seeds);
    }
    ours.Add(s);
    ours.seconds.Add(r.total_seconds);
    nlohmann::json row = {{"scan", dir.filename().string()},
                          {"depth_s", depth_s},
                          {"segment_s", r.total_seconds},
                          {"ours", ScoreJson(s)}};
    if (opt.grabcut) {
      const auto t0 = Clock::now();
      const cv::Mat g = GrabCutLabels(in.image, r.seeds, params.background_window_px / 2);
      const double gs = std::chrono::duration<double>(Clock::now() - t0).count();
      const SegmentationScore gsc = EvaluateSegmentation(scan.gt.labels, g);
      grab.Add(gsc);
      grab.seconds.Add(gs);
      row["grabcut"] = ScoreJson(gsc);
      row["grabcut_s"] = gs;
    }
    if (!opt.json) {
      std::cout << std::fixed << std::setprecision(3) << std::left << std::setw(22)
                << dir.filename().string() << std::right << " objects " << s.objects.size()
                << "  detected " << s.true_positives << "  FP " << s.false_positives << "  F1 "
                << s.mean_f1 << "  P " << s.mean_precision << "  R " << s.mean_recall << "  bd "
                << std::setprecision(2) << s.mean_boundary_px << " px  " << std::setprecision(3)
                << r.total_seconds << " s";
      if (opt.grabcut) std::cout << "  | grabCut F1 " << row["grabcut"]["mean_f1"].get<double>();
      std::cout << "\n";
    }
    per_scan.push_back(row);
  }
  nlohmann::json j = {
      {"suite", opt.suite},
      {"split", opt.split},
      {"depth", opt.depth},
      {"T", params.T},
      {"nu", params.nu},
      {"scans", per_scan},
      {"seed_method", params.seed_method == SeedMethod::kPlane ? "plane" : "contours"},
      {"ours", ours.Json()}};
  if (opt.grabcut) j["grabcut"] = grab.Json();
  if (opt.json) {
    PrintJson(j);
    return 0;
  }
  auto row36 = [](const std::string& name, const MethodStats& m) {
    std::cout << std::left << std::setw(26) << name << std::right << std::fixed
              << std::setprecision(4) << std::setw(8) << m.f1.Mean() << std::setw(8) << m.f1.Sd()
              << std::setw(10) << m.precision.Mean() << std::setw(8) << m.precision.Sd()
              << std::setw(10) << m.recall.Mean() << std::setw(8) << m.recall.Sd() << "\n";
  };
  auto row37 = [](const std::string& name, const MethodStats& m) {
    std::cout << std::left << std::setw(26) << name << std::right << std::fixed
              << std::setprecision(3) << std::setw(8) << m.mean_b.Mean() << std::setw(8)
              << m.mean_b.Sd() << std::setw(10) << m.max_b.Mean() << std::setw(8) << m.max_b.Sd()
              << "\n";
  };
  std::cout << "\nTable 3.6: F1, precision, recall (" << ours.f1.v.size()
            << " detected objects, depth: " << opt.depth << ")\n"
            << std::left << std::setw(26) << "method" << std::right << std::setw(8) << "F1"
            << std::setw(8) << "sd" << std::setw(10) << "prec" << std::setw(8) << "sd"
            << std::setw(10) << "recall" << std::setw(8) << "sd"
            << "\n";
  row36("armeye (chapter 3)", ours);
  if (opt.grabcut) row36("OpenCV grabCut, our seeds", grab);
  std::cout << "\nTable 3.7: distance to the true boundary (px)\n"
            << std::left << std::setw(26) << "method" << std::right << std::setw(8) << "mean"
            << std::setw(8) << "sd" << std::setw(10) << "max" << std::setw(8) << "sd"
            << "\n";
  row37("armeye (chapter 3)", ours);
  if (opt.grabcut) row37("OpenCV grabCut, our seeds", grab);
  const auto det = j["ours"]["detection"];
  std::cout << "\nDetection (3.7.1): precision " << det["precision"].get<double>() << ", recall "
            << det["recall"].get<double>() << " (TP " << ours.tp << ", FP " << ours.fp << ", FN "
            << ours.fn << ")\nSegmentation time per scan " << ours.seconds.Mean() << " s";
  if (opt.grabcut) std::cout << "; grabCut " << grab.seconds.Mean() << " s";
  std::cout << "\n";
  return 0;
}

void SetupEvalSegment(CLI::App& app, Run& run) {
  auto opt = std::make_shared<EvalSegmentOptions>();
  app.add_option("truth", opt->truth, "Ground-truth labels.png (uint16)");
  app.add_option("predicted", opt->predicted, "Predicted labels.png (uint16)");
  app.add_option("--suite", opt->suite, "Suite mode: folder of labelled scans");
  app.add_option("--split", opt->split, "Suite mode: all, train (even positions) or test (odd)")
      ->check(CLI::IsMember({"all", "train", "test"}));
  app.add_option("--depth", opt->depth, "Suite mode: reconstruct (default) or gt")
      ->check(CLI::IsMember({"reconstruct", "gt"}));
  app.add_option("--params", opt->params, "Suite mode: params.yaml");
  AddSegmentOverrideOptions(app, &opt->overrides);
  app.add_option("--depth-cache", opt->depth_cache,
                 "Suite mode, --depth reconstruct: folder of reconstructed depth and confidence "
                 "(<scan>.f32, <scan>.conf.f32), written when missing, read when present (delete "
                 "it when the depth code changes)");
  app.add_option("--save-labels", opt->save_labels,
                 "Suite mode: folder for each scan's <scan>.labels.png and <scan>.seeds.png "
                 "(uint16, as `armeye segment` writes them; seeds: 65535 = background)");
  app.add_flag("--grabcut", opt->grabcut, "Suite mode: also run OpenCV grabCut from our seeds");
  app.add_flag("--json", opt->json, "Print one JSON object");
  app.footer(
      "Example: armeye eval segment scans/touching-1/gt/labels.png /tmp/seg/labels.png\n"
      "Example: armeye eval segment --suite /tmp/tabletop --split test --params "
      "configs/segment_params.yaml --grabcut");
  run = [opt] {
    if (!opt->suite.empty()) return RunSuite(*opt);
    if (opt->truth.empty() || opt->predicted.empty()) {
      throw std::runtime_error("eval segment: give <truth> <predicted> or --suite <dir>");
    }
    const cv::Mat t = ReadLabelsPng(opt->truth);
    const cv::Mat p = ReadLabelsPng(opt->predicted);
    if (t.size() != p.size()) {
      throw std::runtime_error(opt->predicted + ": size differs from " + opt->truth);
    }
    const SegmentationScore s = EvaluateSegmentation(t, p);
    if (opt->json) {
      PrintJson(ScoreJson(s));
      return 0;
    }
    std::cout << std::fixed << std::setprecision(3) << "  true  pred   precision  recall  F1     "
              << "mean bd  max bd (px)\n";
    for (const ObjectScore& o : s.objects) {
      std::cout << std::setw(6) << o.truth_id << std::setw(6) << o.predicted_id;
      if (!o.predicted_id) {
        std::cout << "   not detected\n";
        continue;
      }
      std::cout << std::setw(12) << o.precision << std::setw(8) << o.recall << std::setw(7) << o.f1
                << std::setw(9) << o.mean_boundary_px << std::setw(9) << o.max_boundary_px << "\n";
    }
    std::cout << "mean  F1 " << s.mean_f1 << "  precision " << s.mean_precision << "  recall "
              << s.mean_recall << "  boundary " << s.mean_boundary_px << " px (max "
              << s.mean_max_boundary_px << ")\n"
              << "detection  precision " << s.detection_precision << "  recall "
              << s.detection_recall << "  (TP " << s.true_positives << ", FP " << s.false_positives
              << ", FN " << s.false_negatives << ")\n";
    return 0;
  };
}

}  // namespace

ARMEYE_COMMAND("eval segment", "Score a segmentation against ground truth (thesis 3.7), or a suite",
               SetupEvalSegment);

}  // namespace armeye::cli
