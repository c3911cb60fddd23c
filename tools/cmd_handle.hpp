// Shared by the handle commands (cmd_handle.cpp defines these): `armeye handle`,
// `armeye eval handle` and `armeye eval handle-suite`.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "armeye/core/camera.hpp"
#include "armeye/core/scan.hpp"
#include "armeye/perception/handle.hpp"
#include "armeye/perception/handle_eval.hpp"

namespace armeye::cli {

/// Where the reference depth comes from and how the finder is set up.
struct HandleJob {
  std::string depth_path;             ///< a depth PNG in the scan's depth_unit_m; empty = not given
  std::string confidence_path;        ///< its confidence.png (with depth_path); empty = none
  bool gt_depth = false;              ///< use the scan's ground-truth reference depth
  std::string depth_method = "fast";  ///< ReconstructDepth's method when neither is given
  bool thesis = false;                ///< HandleOptions::Thesis() instead of the defaults
  double bandwidth_m = 0.0;           ///< > 0 overrides h
  int seeds = 0;                      ///< > 0 overrides the number of mean shift seeds
  double ransac_threshold_m = 0.0;    ///< > 0 overrides t
  /// Reconstructed depth only: points whose depth confidence is below this are not given to the
  /// finder (0 = every estimate).
  double min_confidence = 0.0;
  /// >= 0 overrides HandleOptions::min_door_fit_confidence.
  double door_fit_confidence = -1.0;
  /// The door line from the cloud only (HandleOptions::door_views off).
  bool no_door_views = false;

  HandleOptions Options() const;
};

/// Adds --depth (unless `with_depth_file` is false), --gt-depth, --depth-method, --thesis,
/// --bandwidth-m, --seeds, --ransac-threshold-m, --min-confidence, --door-fit-confidence and
/// --no-door-views.
void AddHandleJobOptions(CLI::App& app, HandleJob* job, bool with_depth_file);

struct HandleRun {
  std::string depth_source;  ///< "ground truth", the PNG's path, or "reconstructed (fast)"
  double depth_ms = 0.0;     ///< reading or reconstructing the depth
  cv::Mat points_base_m;     ///< what the finder saw
  PinholeCamera camera;      ///< the pixel grid of points_base_m (undistorted when reconstructed)
  cv::Mat image;             ///< the reference appearance on that grid
  cv::Mat confidence;        ///< reconstructed depth's confidence (CV_32F); empty otherwise
  HandleResult result;
};

/// Gets the reference depth as the job says (ground truth, a PNG on the grid `armeye reconstruct`
/// writes, or ReconstructDepth), makes the base-frame cloud and finds the handle. Throws
/// std::runtime_error naming the scan or file (missing ground truth, wrong depth size, a scan
/// depth reconstruction refuses).
HandleRun RunHandle(const Scan& scan, const std::string& scan_path, const HandleJob& job);

/// handle.json: the issue 3 box schema plus status, detail, door_normal_base, door_offset_m,
/// n_points, confidence, clusters and timings_ms.
nlohmann::json HandleResultToJson(const HandleResult& r);

/// The comparison of a result with a true box, for --json and the suite.
nlohmann::json HandleErrorsToJson(const HandleErrors& e);

/// Writes handle.json (with "scan" and "depth_source"), handle.ply (the handle points with the
/// reference colours) and overlay.png into dir (created). Returns handle.json's object.
nlohmann::json WriteHandleOutputs(const std::filesystem::path& dir, const Scan& scan,
                                  const HandleRun& run);

}  // namespace armeye::cli
