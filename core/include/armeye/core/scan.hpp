// A scan: what the arm's camera saw during one acquisition (SCAN_FORMAT.md, armeye-scan/1).
//
// Pure data. Reading and writing scan folders is armeye_io's job (armeye/io/scan_io.hpp).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "armeye/core/camera.hpp"
#include "armeye/core/cloud.hpp"

namespace armeye {

/// One posed image.
struct ScanFrame {
  cv::Mat image;  ///< CV_8UC1 gray or CV_8UC3 BGR, camera size
  Eigen::Isometry3d T_base_camera = Eigen::Isometry3d::Identity();  ///< camera -> base
  std::optional<std::vector<double>> joints_rad;                    ///< encoder readings at capture
  std::optional<std::int64_t> stamp_ns;                             ///< capture time
  cv::Mat gt_depth_m;         ///< CV_32F metres, NaN = unknown; empty when absent
  std::string image_path;     ///< as written in scan.yaml (relative to the folder)
  std::string gt_depth_path;  ///< as written in scan.yaml, empty when absent
};

/// A door handle box as gt/handle.json and handle finders write it (issue 3 schema).
struct HandleTruth {
  bool found = false;
  OrientedBox box;  ///< base frame; axes rows = long, second, door normal toward the camera
};

/// Optional ground truth of the reference view.
struct ScanGroundTruth {
  cv::Mat labels;  ///< CV_16U instance ids, 0 = background; empty when absent
  std::string labels_path;
  std::optional<HandleTruth> handle;  ///< present when the scene has a door handle
  std::string handle_path;
};

struct Scan {
  std::string name;
  std::string source;
  double depth_unit_m = 0.001;  ///< unit of every 16-bit depth PNG of the scan
  PinholeCamera camera;
  int reference = 0;  ///< index into frames
  std::vector<ScanFrame> frames;
  cv::Mat appearance;  ///< reference image without projected pattern; empty when absent
  std::string appearance_path;
  ScanGroundTruth gt;
  std::string incomplete_reason;  ///< non-empty when the acquisition stopped early, and why

  const ScanFrame& ref() const { return frames.at(static_cast<std::size_t>(reference)); }
  /// The reference image segmentation should look at: appearance when present.
  const cv::Mat& ReferenceAppearance() const {
    return appearance.empty() ? ref().image : appearance;
  }
  /// Camera-centre distances from the reference to every other frame, metres (min, max);
  /// (0, 0) for a single frame.
  std::pair<double, double> BaselineRangeM() const;
  /// False with a sentence when the in-memory scan breaks the contract (sizes, reference, camera).
  bool IsValid(std::string* error) const;
};

}  // namespace armeye
