// armeye segment <scan> --out <dir>: every object in the reference view (thesis chapter 3),
// also on a bare RGB-D pair (--rgb --depth-mm --camera); with --seed U,V the one object at that
// pixel (thesis chapter 4, or the chapter-3 / Bjorkman-Kragic energies with --method).
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>

#include <yaml-cpp/yaml.h>
#include <opencv2/imgproc.hpp>

#include "armeye/io/image_io.hpp"
#include "armeye/io/json.hpp"
#include "armeye/io/ply.hpp"
#include "armeye/io/scan_io.hpp"
#include "armeye/perception/depth.hpp"
#include "armeye/perception/segment.hpp"
#include "armeye/perception/segment_oneclick.hpp"
#include "command.hpp"
#include "segment_params_file.hpp"

namespace armeye::cli {
namespace {

namespace fs = std::filesystem;

struct SegmentCliOptions {
  std::string scan;
  std::string out;
  std::string depth;
  std::string confidence;
  bool gt_depth = false;
  std::string params;
  std::string oneclick_params;
  SegmentOverrides overrides;
  std::string rgb;
  std::string depth_mm;
  std::string camera;
  std::string seed;
  std::string method = "ch4";
  bool json = false;
};

// "U,V" -> pixel; throws the one-line error for anything else.
cv::Point ParseSeed(const std::string& text) {
  const std::size_t comma = text.find(',');
  auto bad = [&] {
    return std::runtime_error("segment: --seed '" + text +
                              "': expected U,V (pixel column,row, integers)");
  };
  if (comma == std::string::npos) throw bad();
  auto parse = [&](const std::string& t) {
    std::size_t used = 0;
    int v = 0;
    try {
      v = std::stoi(t, &used);
    } catch (const std::exception&) {
      throw bad();
    }
    if (used != t.size()) throw bad();
    return v;
  };
  return {parse(text.substr(0, comma)), parse(text.substr(comma + 1))};
}

PinholeCamera ReadCameraYaml(const std::string& path) {
  YAML::Node n;
  try {
    n = YAML::LoadFile(path);
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": cannot read camera: " + e.what());
  }
  PinholeCamera c;
  try {
    c.width = n["width"].as<int>();
    c.height = n["height"].as<int>();
    c.fx = n["fx"].as<double>();
    c.fy = n["fy"].as<double>();
    c.cx = n["cx"].as<double>();
    c.cy = n["cy"].as<double>();
  } catch (const std::exception&) {
    throw std::runtime_error(path + ": camera needs width, height, fx, fy, cx, cy");
  }
  std::string error;
  if (!c.IsValid(&error)) throw std::runtime_error(path + ": " + error);
  return c;
}

cv::Scalar Colour(int id) {
  static const int kPalette[][3] = {
      {230, 25, 75},  {60, 180, 75},   {255, 225, 25}, {0, 130, 200},
      {245, 130, 48}, {145, 30, 180},  {70, 240, 240}, {240, 50, 230},
      {210, 245, 60}, {250, 190, 212}, {0, 128, 128},  {220, 190, 255},
      {170, 110, 40}, {255, 250, 200}, {128, 0, 0},    {170, 255, 195}};
  const int* c = kPalette[(id - 1) % 16];
  return cv::Scalar(c[2], c[1], c[0]);
}

cv::Mat ToBgr(const cv::Mat& image) {
  cv::Mat bgr;
  if (image.channels() == 1) {
    cv::cvtColor(image, bgr, cv::COLOR_GRAY2BGR);
  } else {
    bgr = image.clone();
  }
  return bgr;
}

cv::Mat Overlay(const cv::Mat& image, const cv::Mat& labels, const SegmentResult& r) {
  cv::Mat out = ToBgr(image);
  cv::Mat tint = out.clone();
  for (const SegmentedObject& o : r.objects) tint.setTo(Colour(o.id), labels == o.id);
  cv::addWeighted(out, 0.5, tint, 0.5, 0, out);
  for (const SegmentedObject& o : r.objects) {
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(labels == o.id, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    cv::drawContours(out, contours, -1, Colour(o.id), 2);
    const cv::Point at(o.bbox_px.x + o.bbox_px.width / 2 - 6,
                       o.bbox_px.y + o.bbox_px.height / 2 + 6);
    cv::putText(out, std::to_string(o.id), at, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(0, 0, 0),
                3);
    cv::putText(out, std::to_string(o.id), at, cv::FONT_HERSHEY_SIMPLEX, 0.6,
                cv::Scalar(255, 255, 255), 1);
  }
  return out;
}

cv::Mat SeedImage(const cv::Mat& image, const SeedResult& s) {
  cv::Mat gray;
  cv::cvtColor(ToBgr(image), gray, cv::COLOR_BGR2GRAY);
  cv::Mat out;
  cv::cvtColor(gray / 3, out, cv::COLOR_GRAY2BGR);
  out.setTo(cv::Scalar(90, 90, 90), s.seeds == kBackgroundSeed);
  for (int id = 1; id <= s.objects; ++id) out.setTo(Colour(id), s.seeds == id);
  out.setTo(cv::Scalar(255, 255, 255), s.boundary);
  return out;
}

cv::Mat OneClickOverlay(const cv::Mat& image, const OneClickResult& r) {
  cv::Mat out = ToBgr(image);
  cv::Mat tint = out.clone();
  tint.setTo(Colour(1), r.mask);
  cv::addWeighted(out, 0.5, tint, 0.5, 0, out);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(r.mask.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  cv::drawContours(out, contours, -1, Colour(1), 2);
  cv::rectangle(out, r.window, cv::Scalar(200, 200, 200), 1);
  cv::drawMarker(out, r.seed_px, cv::Scalar(0, 0, 0), cv::MARKER_CROSS, 15, 4);
  cv::drawMarker(out, r.seed_px, cv::Scalar(255, 255, 255), cv::MARKER_CROSS, 15, 2);
  return out;
}

nlohmann::json MatrixJson(const Eigen::Matrix4d& m) {
  nlohmann::json j = nlohmann::json::array();
  for (int i = 0; i < 4; ++i) j.push_back({m(i, 0), m(i, 1), m(i, 2), m(i, 3)});
  return j;
}

nlohmann::json BoxJson(const OrientedBox& b) {
  return {{"center_m", {b.center_m.x(), b.center_m.y(), b.center_m.z()}},
          {"axes",
           {{b.axes(0, 0), b.axes(0, 1), b.axes(0, 2)},
            {b.axes(1, 0), b.axes(1, 1), b.axes(1, 2)},
            {b.axes(2, 0), b.axes(2, 1), b.axes(2, 2)}}},
          {"size_m", {b.size_m.x(), b.size_m.y(), b.size_m.z()}}};
}

nlohmann::json OneClickJson(const OneClickResult& r) {
  nlohmann::json history = nlohmann::json::array();
  for (const OneClickIteration& h : r.history) {
    history.push_back({{"iteration", h.iteration},
                       {"object_px", h.object_px},
                       {"changed_px", h.changed_px},
                       {"energy", h.energy},
                       {"ellipsoid_k", h.ellipsoid_k},
                       {"dml_triplets", h.dml_triplets},
                       {"dml_violations", h.dml_violations},
                       {"dml_loss", h.dml_loss},
                       {"event", h.event},
                       {"seconds", h.seconds}});
  }
  nlohmann::json timings = nlohmann::json::object();
  for (const auto& [stage, t] : r.timings_s) timings[stage] = t;
  nlohmann::json j = {
      {"method", OneClickMethodName(r.method)},
      {"seed_px", {r.seed_px.x, r.seed_px.y}},
      {"seed_depth_px", {r.seed_depth_px.x, r.seed_depth_px.y}},
      {"seed_point_base_m",
       {r.seed_point_base_m.x(), r.seed_point_base_m.y(), r.seed_point_base_m.z()}},
      {"window_px", {r.window.x, r.window.y, r.window.width, r.window.height}},
      {"pixels", r.pixels},
      {"points", r.points},
      {"bbox_px", {r.bbox_px.x, r.bbox_px.y, r.bbox_px.width, r.bbox_px.height}},
      {"centroid_base_m", {r.centroid_base_m.x(), r.centroid_base_m.y(), r.centroid_base_m.z()}},
      {"box_base", BoxJson(r.box_base)},
      {"outcome", OneClickOutcomeName(r.outcome)},
      {"collapse_detected", r.collapse_detected},
      {"growth_detected", r.growth_detected},
      {"message", r.message},
      {"iterations", history},
      {"timings_s", timings},
      {"total_s", r.total_seconds},
      {"cloud", "object_1.ply"}};
  if (r.method == OneClickMethod::kChapter4) {
    j["metrics"] = {
        {"convex", MatrixJson(r.metrics[0])},
        {"concave", MatrixJson(r.metrics[1])},
        {"undetermined", MatrixJson(r.metrics[2])},
        {"rho", {"appearance", "texture", "depth", "normal_angle"}},
        {"rho_scale", {r.rho_scale[0], r.rho_scale[1], r.rho_scale[2], r.rho_scale[3]}}};
    const Ellipsoid& e = r.ellipsoid;
    j["ellipsoid"] = {{"valid", e.valid},
                      {"k", e.k},
                      {"center_camera_m", {e.center_m.x(), e.center_m.y(), e.center_m.z()}},
                      {"radii_m", {e.radii_m.x(), e.radii_m.y(), e.radii_m.z()}}};
    const Eigen::Vector4d& sp = r.support_plane_base;
    j["support_plane_base"] =
        sp.head<3>().squaredNorm() > 0
            ? nlohmann::json{{"normal", {sp[0], sp[1], sp[2]}}, {"d_m", sp[3]}}
            : nlohmann::json(nullptr);
  }
  return j;
}

nlohmann::json ObjectJson(const SegmentedObject& o) {
  return {
      {"id", o.id},
      {"pixels", o.pixels},
      {"seed_pixels", o.seed_pixels},
      {"points", o.points},
      {"bbox_px", {o.bbox_px.x, o.bbox_px.y, o.bbox_px.width, o.bbox_px.height}},
      {"centroid_base_m", {o.centroid_base_m.x(), o.centroid_base_m.y(), o.centroid_base_m.z()}},
      {"box_base",
       {{"center_m", {o.box_base.center_m.x(), o.box_base.center_m.y(), o.box_base.center_m.z()}},
        {"axes",
         {{o.box_base.axes(0, 0), o.box_base.axes(0, 1), o.box_base.axes(0, 2)},
          {o.box_base.axes(1, 0), o.box_base.axes(1, 1), o.box_base.axes(1, 2)},
          {o.box_base.axes(2, 0), o.box_base.axes(2, 1), o.box_base.axes(2, 2)}}},
        {"size_m", {o.box_base.size_m.x(), o.box_base.size_m.y(), o.box_base.size_m.z()}}}},
      {"energy", o.energy},
      {"cloud", "object_" + std::to_string(o.id) + ".ply"}};
}

void SetupSegment(CLI::App& app, Run& run) {
  auto opt = std::make_shared<SegmentCliOptions>();
  app.add_option("scan", opt->scan, "Scan folder (or its scan.yaml); omit with --rgb");
  app.add_option("--out", opt->out, "Output folder (created if missing)")->required();
  app.add_option("--depth", opt->depth,
                 "Reference depth PNG in the scan's depth_unit_m (default: reconstruct, fast)");
  app.add_option("--confidence", opt->confidence,
                 "With --depth: its confidence.png (8-bit, 255 = 1; armeye reconstruct writes it), "
                 "so low-confidence depth seeds no object (seed_min_confidence)");
  app.add_flag("--gt-depth", opt->gt_depth, "Use the scan's ground-truth reference depth");
  app.add_option("--params", opt->params, "Parameters (params.yaml from armeye learn)");
  app.add_option("--oneclick-params", opt->oneclick_params,
                 "One-click mode: parameters of ch4 and bk2010 (configs/oneclick_params.yaml lists "
                 "every key)");
  AddSegmentOverrideOptions(app, &opt->overrides);
  app.add_option("--rgb", opt->rgb, "RGB-D mode: colour image (no scan)");
  app.add_option("--depth-mm", opt->depth_mm, "RGB-D mode: registered uint16 depth in mm");
  app.add_option("--camera", opt->camera, "RGB-D mode: camera.yaml (width height fx fy cx cy)");
  app.add_option("--seed", opt->seed,
                 "One-click mode: segment the object at pixel U,V of the reference view");
  app.add_option("--method", opt->method, "One-click mode: ch4 (default), ch3 or bk2010")
      ->check(CLI::IsMember({"ch4", "ch3", "bk2010"}));
  app.add_flag("--json", opt->json, "Print one JSON object");
  app.footer(
      "With --seed: labels.png (uint16, 1 = the object), overlay.png (seed cross, work window), "
      "object_1.ply, object.json (box, learned matrices, iteration history, outcome) and, for "
      "ch4, unary_llr.png (last unaries' log-likelihood ratio, object likelier = bright).\n"
      "Without: writes labels.png (uint16, 0 = background, 1..N), overlay.png, seeds.png (object "
      "seeds in "
      "colour, background seed grey, boundaries white), object_<id>.ply (base frame; camera frame "
      "in RGB-D mode) and objects.json.\n"
      "Example: armeye segment scans/tabletop_03 --out /tmp/seg03\n"
      "Example: armeye segment --rgb ../shared/data/uois-tabletop-rgbd/rgb_0000.png --depth-mm "
      "../shared/data/uois-tabletop-rgbd/depth_0000.png --camera "
      "../shared/data/uois-tabletop-rgbd/camera.yaml --out /tmp/uois0\n"
      "Example: armeye segment /tmp/table/thin-1 --seed 402,260 --method ch4 --out /tmp/cup");
  run = [opt] {
    // A malformed seed fails before any depth is reconstructed.
    const cv::Point seed = opt->seed.empty() ? cv::Point(-1, -1) : ParseSeed(opt->seed);
    if (!opt->oneclick_params.empty() && opt->seed.empty())
      throw std::runtime_error("--oneclick-params: needs --seed U,V (one-click mode)");
    OneClickOptions oc = ReadOneClickOptionsFile(opt->oneclick_params);
    const SegmentParams params = ReadSegmentParams(opt->params, opt->overrides);
    if (!opt->confidence.empty() && opt->depth.empty())
      throw std::runtime_error("segment: --confidence needs --depth (the depth it belongs to)");
    SegmentInput in;
    std::string source, depth_source, name;
    if (!opt->rgb.empty()) {
      if (!opt->scan.empty()) throw std::runtime_error("segment: give a scan or --rgb, not both");
      if (opt->depth_mm.empty() || opt->camera.empty()) {
        throw std::runtime_error("segment: --rgb needs --depth-mm and --camera");
      }
      in.camera = ReadCameraYaml(opt->camera);
      in.image = ReadImage8(opt->rgb);
      in.depth_m = ReadDepthPng(opt->depth_mm, 0.001);
      if (in.image.size() != in.camera.size()) {
        throw std::runtime_error(opt->rgb + ": image size differs from " + opt->camera);
      }
      if (in.depth_m.size() != in.camera.size()) {
        throw std::runtime_error(opt->depth_mm + ": depth size differs from " + opt->camera);
      }
      name = fs::path(opt->rgb).stem().string();
      depth_source = "rgbd";
    } else {
      if (opt->scan.empty()) throw std::runtime_error("segment: no scan given (or use --rgb)");
      const Scan scan = ReadScan(opt->scan);
      name = scan.name;
      in.T_base_camera = scan.ref().T_base_camera;
      in.camera = scan.camera;
      in.image = scan.ReferenceAppearance();
      if (!opt->depth.empty()) {
        in.depth_m = ReadDepthPng(opt->depth, scan.depth_unit_m);
        depth_source = opt->depth;
        if (!opt->confidence.empty()) {
          in.confidence = ReadConfidencePng(opt->confidence);
          if (in.confidence.size() != in.depth_m.size()) {
            throw std::runtime_error(
                opt->confidence + ": " + std::to_string(in.confidence.cols) + "x" +
                std::to_string(in.confidence.rows) + " confidence, the depth is " +
                std::to_string(in.depth_m.cols) + "x" + std::to_string(in.depth_m.rows));
          }
        }
      } else if (opt->gt_depth) {
        if (scan.ref().gt_depth_m.empty()) {
          throw std::runtime_error(opt->scan + ": --gt-depth: the reference frame has no gt_depth");
        }
        in.depth_m = scan.ref().gt_depth_m;
        depth_source = "ground truth";
      } else {
        const DepthResult d = ReconstructDepth(scan);
        in.depth_m = d.depth_m;
        in.confidence = d.confidence;
        depth_source = "reconstructed (fast)";
      }
      if (in.camera.HasDistortion()) {  // depth of the reference is on the undistorted camera
        in.image = in.camera.UndistortImage(in.image);
        in.camera = in.camera.Undistorted();
      }
      if (in.depth_m.size() != in.camera.size()) {
        throw std::runtime_error((opt->depth.empty() ? opt->scan : opt->depth) +
                                 ": depth size differs from the scan's camera");
      }
    }
    if (!opt->seed.empty()) {
      oc.ch3 = params;
      ParseOneClickMethod(opt->method, &oc.method);
      const OneClickResult r = SegmentAtPixel(in, seed.x, seed.y, oc);
      const fs::path out(opt->out);
      fs::create_directories(out);
      cv::Mat labels(r.mask.size(), CV_16U, cv::Scalar(0));
      labels.setTo(1, r.mask);
      WriteImage(out / "labels.png", labels);
      WriteImage(out / "overlay.png", OneClickOverlay(in.image, r));
      if (!r.unary_llr.empty()) {  // figure 4.3: object likelier = bright
        cv::Mat llr8;
        cv::Mat(-r.unary_llr).convertTo(llr8, CV_8U, 255.0 / 20.0, 127.5);
        WriteImage(out / "unary_llr.png", llr8);
      }
      WritePly(out / "object_1.ply", OrganizedToCloud(r.points_base, ToBgr(in.image), {}, r.mask));
      nlohmann::json j = OneClickJson(r);
      j["scan"] = name;
      j["depth"] = depth_source;
      j["frame"] = opt->rgb.empty() ? "base" : "camera";
      j["out"] = out.string();
      WriteJsonFile(out / "object.json", j);
      if (opt->json) {
        PrintJson(j);
        return 0;
      }
      std::cout << std::fixed << std::setprecision(3) << "scan     " << name << "\n"
                << "depth    " << depth_source << "\n"
                << "seed     (" << seed.x << ", " << seed.y << ") at "
                << r.seed_point_base_m.transpose() << " m\n"
                << "method   " << OneClickMethodName(r.method) << "\n"
                << "object   " << r.pixels << " px, centroid " << r.centroid_base_m.transpose()
                << " m, box " << r.box_base.size_m.transpose() << " m\n";
      for (const OneClickIteration& h : r.history) {
        std::cout << "  iter " << std::setw(2) << h.iteration << "  " << std::setw(6) << h.object_px
                  << " px  changed " << std::setw(6) << h.changed_px << "  energy " << h.energy
                  << (h.event.empty() ? "" : "  " + h.event) << "\n";
      }
      std::cout << "outcome  " << r.message << "\n"
                << "time     " << r.total_seconds << " s\n"
                << "wrote    " << out.string() << "\n";
      return 0;
    }
    const SegmentResult r = Segment(in, params);
    const fs::path out(opt->out);
    fs::create_directories(out);
    WriteImage(out / "labels.png", r.labels);
    WriteImage(out / "overlay.png", Overlay(in.image, r.labels, r));
    WriteImage(out / "seeds.png", SeedImage(in.image, r.seeds));
    nlohmann::json objects = nlohmann::json::array();
    for (const SegmentedObject& o : r.objects) {
      const PointCloud cloud =
          OrganizedToCloud(r.points_base, ToBgr(in.image), {}, r.labels == o.id);
      WritePly(out / ("object_" + std::to_string(o.id) + ".ply"), cloud);
      objects.push_back(ObjectJson(o));
    }
    nlohmann::json timings = nlohmann::json::object();
    for (const auto& [stage, s] : r.timings_s) timings[stage] = s;
    nlohmann::json planes = nlohmann::json::array();
    for (const Eigen::Vector4d& pl : r.seeds.planes_camera) {
      planes.push_back({pl[0], pl[1], pl[2], pl[3]});
    }
    const std::string seed_method = params.seed_method == SeedMethod::kPlane ? "plane" : "contours";
    const nlohmann::json j = {{"scan", name},
                              {"width", r.labels.cols},
                              {"height", r.labels.rows},
                              {"depth", depth_source},
                              {"frame", opt->rgb.empty() ? "base" : "camera"},
                              {"seeds", r.seeds.objects},
                              {"seed_method", seed_method},
                              {"support_planes_camera", planes},
                              {"plane_sigma_1m_m", r.seeds.plane_sigma_1m_m},
                              {"thresholds",
                               {{"depth_gradient", r.seeds.depth_gradient_threshold},
                                {"negative_curvature", r.seeds.curvature_threshold}}},
                              {"T", params.T},
                              {"nu", params.nu},
                              {"objects", objects},
                              {"timings_s", timings},
                              {"total_s", r.total_seconds},
                              {"out", out.string()}};
    WriteJsonFile(out / "objects.json", j);
    if (opt->json) {
      PrintJson(j);
      return 0;
    }
    std::cout << std::fixed << std::setprecision(3) << "scan     " << name << "\n"
              << "depth    " << depth_source << "\n"
              << "seeds    " << r.seeds.objects << " (" << seed_method << "; support planes "
              << r.seeds.planes_camera.size() << "; thresholds: depth gradient "
              << r.seeds.depth_gradient_threshold << ", negative curvature "
              << r.seeds.curvature_threshold << ")\n"
              << "objects  " << r.objects.size() << "\n";
    for (const SegmentedObject& o : r.objects) {
      std::cout << "  " << std::setw(2) << o.id << "  " << std::setw(6) << o.pixels
                << " px  centroid " << o.centroid_base_m.transpose() << " m  box "
                << o.box_base.size_m.transpose() << " m\n";
    }
    std::cout << "time     " << r.total_seconds << " s\n"
              << "wrote    " << out.string() << "\n";
    return 0;
  };
}

}  // namespace

ARMEYE_COMMAND("segment",
               "Segment every object in a scan's reference view (thesis chapter 3), or the one "
               "at --seed U,V (chapter 4)",
               SetupSegment);

}  // namespace armeye::cli
