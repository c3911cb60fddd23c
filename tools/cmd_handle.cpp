// armeye handle <scan> --out <dir>: localize the door handle (thesis 2.3) in a scan.
#include "cmd_handle.hpp"

#include <chrono>
#include <cstdio>
#include <iomanip>
#include <iostream>
#include <limits>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "armeye/core/camera.hpp"
#include "armeye/io/image_io.hpp"
#include "armeye/io/json.hpp"
#include "armeye/io/ply.hpp"
#include "armeye/io/scan_io.hpp"
#include "armeye/perception/depth.hpp"
#include "armeye/perception/handle_overlay.hpp"
#include "command.hpp"

namespace armeye::cli {

HandleOptions HandleJob::Options() const {
  HandleOptions o = thesis ? HandleOptions::Thesis() : HandleOptions{};
  if (bandwidth_m > 0) o.mean_shift.bandwidth_m = bandwidth_m;
  if (seeds > 0) o.mean_shift.n_seeds = seeds;
  if (ransac_threshold_m > 0) o.door.inlier_threshold_m = ransac_threshold_m;
  if (door_fit_confidence >= 0) o.min_door_fit_confidence = door_fit_confidence;
  if (no_door_views) o.door_views.enabled = false;
  std::string why;
  if (!o.IsValid(&why)) throw std::runtime_error("handle options: " + why);
  return o;
}

void AddHandleJobOptions(CLI::App& app, HandleJob* job, bool with_depth_file) {
  if (with_depth_file) {
    app.add_option("--depth", job->depth_path,
                   "Reference depth PNG as `armeye reconstruct` writes it (uint16 in the scan's "
                   "depth_unit_m, 0 = unknown; undistorted grid when the camera has distortion)");
    app.add_option("--confidence", job->confidence_path,
                   "With --depth: its confidence.png (8-bit, 255 = 1), so the door line is fitted "
                   "to the confident points as when reconstructing (armeyed saves both)");
  }
  app.add_flag("--gt-depth", job->gt_depth, "Use the scan's ground-truth reference depth");
  app.add_option("--depth-method", job->depth_method,
                 "Reconstruction when no depth is given: fast (default) or thesis")
      ->check(CLI::IsMember({"fast", "thesis"}));
  app.add_flag("--thesis", job->thesis,
               "The thesis' method only (no robust door refit, merging, growing, specks)");
  app.add_option("--bandwidth-m", job->bandwidth_m, "Mean shift bandwidth h (default 0.01)");
  app.add_option("--seeds", job->seeds, "Mean shift seeds (default 1000)");
  app.add_option("--ransac-threshold-m", job->ransac_threshold_m,
                 "RANSAC inlier threshold t (default 0.01)");
  app.add_option("--min-confidence", job->min_confidence,
                 "Reconstructed depth (or --confidence): drop points whose confidence is below "
                 "this")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--door-fit-confidence", job->door_fit_confidence,
                 "Reconstructed depth: only points this confident fit the door line (default 0.3)")
      ->check(CLI::Range(0.0, 1.0));
  app.add_flag("--no-door-views", job->no_door_views,
               "Fit the door line to the cloud only, not refined against the scan's images");
}

HandleRun RunHandle(const Scan& scan, const std::string& scan_path, const HandleJob& job) {
  if (!job.confidence_path.empty() && job.depth_path.empty())
    throw std::runtime_error("--confidence needs --depth (the depth it belongs to)");
  if (!job.depth_path.empty() && job.gt_depth)
    throw std::runtime_error("--depth and --gt-depth exclude each other");
  HandleRun run;
  const auto t0 = std::chrono::steady_clock::now();
  run.camera = scan.camera;
  run.image = scan.ReferenceAppearance();
  cv::Mat depth_m;
  if (job.gt_depth) {
    depth_m = scan.ref().gt_depth_m;
    if (depth_m.empty())
      throw std::runtime_error(scan_path + ": reference frame " + std::to_string(scan.reference) +
                               ": no gt_depth for --gt-depth");
    run.depth_source = "ground truth";
  } else {
    if (scan.camera.HasDistortion()) {
      // Reconstructed depth is on the undistorted grid of the same K.
      run.camera = scan.camera.Undistorted();
      run.image = scan.camera.UndistortImage(run.image);
    }
    if (!job.depth_path.empty()) {
      depth_m = ReadDepthPng(job.depth_path, scan.depth_unit_m);
      if (depth_m.size() != scan.camera.size()) {
        std::ostringstream s;
        s << job.depth_path << ": " << depth_m.cols << "x" << depth_m.rows
          << " depth, the scan's camera is " << scan.camera.width << "x" << scan.camera.height;
        throw std::runtime_error(s.str());
      }
      run.depth_source = job.depth_path;
      if (!job.confidence_path.empty()) {
        run.confidence = ReadConfidencePng(job.confidence_path);
        if (run.confidence.size() != depth_m.size()) {
          std::ostringstream s;
          s << job.confidence_path << ": " << run.confidence.cols << "x" << run.confidence.rows
            << " confidence, the depth is " << depth_m.cols << "x" << depth_m.rows;
          throw std::runtime_error(s.str());
        }
      }
    } else {
      DepthOptions o;
      if (!ParseDepthMethod(job.depth_method, &o.method))
        throw std::runtime_error("--depth-method: expected fast or thesis, got " +
                                 job.depth_method);
      DepthResult r;
      try {
        r = ReconstructDepth(scan, o);
      } catch (const std::invalid_argument& e) {
        throw std::runtime_error(scan_path + ": " + e.what());
      }
      run.depth_source = "reconstructed (" + ToString(o.method) + ")";
      run.camera = r.camera;
      run.points_base_m = r.points_base;
      run.confidence = r.confidence;
    }
  }
  if (run.points_base_m.empty())
    run.points_base_m = DepthToPointsBase(depth_m, run.camera, scan.ref().T_base_camera);
  if (job.min_confidence > 0.0) {
    if (run.confidence.empty())
      throw std::runtime_error(
          "--min-confidence needs a confidence: reconstructed depth, or "
          "--depth with --confidence");
    run.points_base_m.setTo(cv::Scalar::all(std::numeric_limits<float>::quiet_NaN()),
                            run.confidence < job.min_confidence);
  }
  run.depth_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  run.result = FindHandle(run.points_base_m, scan.ref().T_base_camera.translation(), job.Options(),
                          run.confidence, &scan);
  return run;
}

namespace {
nlohmann::json Vec(const Eigen::Vector3d& v) {
  return {v.x(), v.y(), v.z()};
}
}  // namespace

nlohmann::json HandleResultToJson(const HandleResult& r) {
  HandleTruth h;
  h.found = r.found();
  h.box = r.box;
  nlohmann::json j = HandleToJson(h);
  j["status"] = ToString(r.status);
  if (!r.detail.empty()) j["detail"] = r.detail;
  j["door_normal_base"] = Vec(r.door_normal_base);
  j["door_offset_m"] = r.door_offset_m;
  j["n_points"] = r.n_points;
  const HandleConfidence& c = r.confidence;
  j["confidence"] = {{"n_points", c.n_points},
                     {"separation_m", c.separation_m},
                     {"valley_ratio", c.valley_ratio},
                     {"fill_fraction", c.fill_fraction},
                     {"door_inlier_fraction", c.door_inlier_fraction},
                     {"door_noise_m", c.door_noise_m},
                     {"local_noise_m", c.local_noise_m},
                     {"score_threshold_m", c.score_threshold_m},
                     {"n_speck_points", c.n_speck_points},
                     {"n_merged_components", c.n_merged_components},
                     {"n_grown_points", c.n_grown_points},
                     {"door_behind_steps", c.door_behind_steps},
                     {"n_door_fit_points", c.n_door_fit_points},
                     {"grow_band_m", {c.grow_band_m[0], c.grow_band_m[1]}},
                     {"door_views",
                      {{"refined", c.door_views.refined},
                       {"n_pixels", c.door_views.n_pixels},
                       {"n_views", c.door_views.n_views},
                       {"n_points", c.door_views.n_points},
                       {"n_inliers", c.door_views.n_inliers},
                       {"residual_sigma_m", c.door_views.residual_sigma_m},
                       {"angle_change_deg", c.door_views.angle_change_deg},
                       {"offset_change_m", c.door_views.offset_change_m}}}};
  j["clusters"] = {{"offsets_m", r.cluster_offsets_m},
                   {"counts", r.cluster_counts},
                   {"door", r.door_cluster},
                   {"handle", r.handle_cluster}};
  j["n_finite_points"] = r.n_finite_points;
  const HandleTimings& t = r.timings;
  j["timings_ms"] = {{"door", t.door_ms},
                     {"mean_shift", t.mean_shift_ms},
                     {"components", t.components_ms},
                     {"box", t.box_ms},
                     {"total", t.door_ms + t.mean_shift_ms + t.components_ms + t.box_ms}};
  return j;
}

nlohmann::json HandleErrorsToJson(const HandleErrors& e) {
  return {{"center_error_mm", e.center_error_m * 1e3},
          {"size_error_mm", Vec(e.size_error_m * 1e3)},
          {"iou", e.iou},
          {"normal_error_deg", e.normal_error_deg},
          {"front_protrusion_mm", e.front_protrusion_m * 1e3},
          {"side_protrusion_mm", e.side_protrusion_m * 1e3},
          {"excess_mm", e.excess_m * 1e3},
          {"types", e.Types()},
          {"L", e.larger},
          {"F", e.front},
          {"S", e.side},
          {"M", e.misaligned}};
}

nlohmann::json WriteHandleOutputs(const std::filesystem::path& dir, const Scan& scan,
                                  const HandleRun& run) {
  nlohmann::json j = HandleResultToJson(run.result);
  j["scan"] = scan.name;
  j["depth_source"] = run.depth_source;
  std::optional<OrientedBox> truth;
  if (scan.gt.handle && scan.gt.handle->found) truth = scan.gt.handle->box;
  const cv::Mat overlay = RenderHandleOverlay(run.image, run.camera, scan.ref().T_base_camera,
                                              run.points_base_m, run.result, truth);
  const PointCloud cloud =
      OrganizedToCloud(run.points_base_m, run.image, {}, run.result.handle_mask);
  std::filesystem::create_directories(dir);
  WriteJsonFile(dir / "handle.json", j);
  WritePly(dir / "handle.ply", cloud);
  WriteImage(dir / "overlay.png", overlay);
  return j;
}

namespace {

struct HandleCommand {
  std::string scan;
  std::string out;
  bool json = false;
  HandleJob job;
};

void PrintText(const Scan& scan, const HandleRun& run, const nlohmann::json& vs_truth,
               const std::string& out) {
  const HandleResult& r = run.result;
  const HandleConfidence& c = r.confidence;
  const HandleTimings& t = r.timings;
  std::cout << std::fixed << std::setprecision(1) << "scan        " << scan.name
            << " (depth: " << run.depth_source << ")\n"
            << "status      " << ToString(r.status) << (r.detail.empty() ? "" : ": " + r.detail)
            << "\n";
  if (r.found()) {
    const auto& b = r.box;
    std::cout << std::setprecision(4) << "centre      " << b.center_m.x() << " " << b.center_m.y()
              << " " << b.center_m.z() << " m (base)\n"
              << std::setprecision(1) << "size        " << b.size_m.x() * 1e3 << " x "
              << b.size_m.y() * 1e3 << " x " << b.size_m.z() * 1e3
              << " mm (long, second, out of the door)\n"
              << std::setprecision(4) << "door normal " << r.door_normal_base.x() << " "
              << r.door_normal_base.y() << " " << r.door_normal_base.z() << "\n"
              << std::setprecision(1) << "points      " << r.n_points << " (separation "
              << c.separation_m * 1e3 << " mm, valley " << std::setprecision(2) << c.valley_ratio
              << ", fill " << c.fill_fraction << ", door inliers " << std::setprecision(0)
              << c.door_inlier_fraction * 100 << " %)\n";
  }
  if (!vs_truth.is_null()) {
    std::cout << std::setprecision(1) << "vs truth    centre "
              << vs_truth["center_error_mm"].get<double>() << " mm, IoU " << std::setprecision(2)
              << vs_truth["iou"].get<double>() << ", normal "
              << vs_truth["normal_error_deg"].get<double>() << " deg, errors "
              << (vs_truth["types"].get<std::string>().empty()
                      ? "none"
                      : vs_truth["types"].get<std::string>())
              << "\n";
  }
  std::cout << std::setprecision(1) << "time        door " << t.door_ms << " ms, mean shift "
            << t.mean_shift_ms << " ms, components " << t.components_ms << " ms, box " << t.box_ms
            << " ms\n"
            << "wrote       " << out << "/{handle.json, handle.ply, overlay.png}\n";
}

void SetupHandle(CLI::App& app, Run& run) {
  auto opt = std::make_shared<HandleCommand>();
  app.add_option("scan", opt->scan, "Scan folder (or its scan.yaml)")->required();
  app.add_option("--out", opt->out, "Output folder for handle.json, handle.ply, overlay.png")
      ->required();
  app.add_flag("--json", opt->json, "Print one JSON object (handle.json plus vs_truth)");
  AddHandleJobOptions(app, &opt->job, true);
  app.footer(
      "Without --depth or --gt-depth the depth is reconstructed from the scan's frames.\n"
      "Example: armeye handle /tmp/door/paint-lever --out /tmp/handle/paint-lever\n"
      "handle.json: {found, status, center_base_m, axes_base, size_m, door_normal_base, n_points,\n"
      "confidence: {separation_m, valley_ratio, fill_fraction, ...}, ...}; axes rows are the long\n"
      "axis, the second axis and the door normal toward the camera (base frame).");
  run = [opt] {
    const Scan scan = ReadScan(opt->scan);
    const HandleRun hr = RunHandle(scan, opt->scan, opt->job);
    nlohmann::json j = WriteHandleOutputs(opt->out, scan, hr);
    nlohmann::json vs_truth;
    if (scan.gt.handle && scan.gt.handle->found && hr.result.found())
      vs_truth = HandleErrorsToJson(
          CompareHandleBoxes(scan.gt.handle->box, hr.result.box, hr.result.door_normal_base));
    if (opt->json) {
      if (!vs_truth.is_null()) j["vs_truth"] = vs_truth;
      j["out"] = opt->out;
      PrintJson(j);
    } else {
      PrintText(scan, hr, vs_truth, opt->out);
    }
    return 0;
  };
}

}  // namespace

ARMEYE_COMMAND("handle", "Localize the door handle in a scan (thesis 2.3): box, normal, confidence",
               SetupHandle);

}  // namespace armeye::cli
