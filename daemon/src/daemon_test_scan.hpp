// A small synthetic scan with ground truth for the daemon's tests: a door plane 0.5 m in front
// of the camera, a handle (label 1) standing 5 cm out of it and a second object (label 2), with
// gt depth, labels and the handle box consistent with each other.
#pragma once

#include <filesystem>

#include <opencv2/imgproc.hpp>

#include "armeye/core/camera.hpp"
#include "armeye/io/scan_io.hpp"

namespace armeye::daemon::testing {

/// Camera looking along base +x from (0, 0, 1) m: camera x = base -y, camera y = base -z.
inline Eigen::Isometry3d CameraPose(double x_offset_m) {
  Eigen::Matrix3d R;
  R << 0, 0, 1,  //
      -1, 0, 0,  //
      0, -1, 0;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = Eigen::Vector3d(0.0, -x_offset_m, 1.0);
  return T;
}

inline Scan MakeDoorScan() {
  Scan scan;
  scan.name = "daemon-test-door";
  scan.source = "synthetic (daemon tests)";
  scan.depth_unit_m = 0.0001;
  scan.camera.width = 64;
  scan.camera.height = 48;
  scan.camera.fx = scan.camera.fy = 60.0;
  scan.camera.cx = 31.5;
  scan.camera.cy = 23.5;
  scan.reference = 1;
  cv::Mat depth(48, 64, CV_32F, cv::Scalar(0.5f));
  cv::Mat labels(48, 64, CV_16U, cv::Scalar(0));
  const cv::Rect handle(20, 20, 20, 8), other(4, 32, 10, 10);
  depth(handle).setTo(0.45f);
  labels(handle).setTo(1);
  depth(other).setTo(0.48f);
  labels(other).setTo(2);
  depth.at<float>(0, 0) = NAN;  // one unknown pixel
  for (int i = 0; i < 3; ++i) {
    ScanFrame f;
    f.image = cv::Mat(48, 64, CV_8UC3);
    for (int v = 0; v < 48; ++v) {
      for (int u = 0; u < 64; ++u) {
        f.image.at<cv::Vec3b>(v, u) = cv::Vec3b(u * 4, v * 5, (u + v + 40 * i) % 256);
      }
    }
    f.T_base_camera = CameraPose(0.01 * (i - 1));
    f.joints_rad = std::vector<double>{0.1 * i, 0.2, 0.3, 0.4, 0.5};
    f.stamp_ns = 1000 * i;
    if (i == 1) f.gt_depth_m = depth;
    scan.frames.push_back(f);
  }
  scan.gt.labels = labels;
  // The handle's box from its pixels: camera-frame extents at 0.45 m, to the door at 0.5 m.
  const PinholeCamera& c = scan.camera;
  const Eigen::Vector3d a = c.Unproject({20.0 - 0.5, 20.0 - 0.5}, 0.45);
  const Eigen::Vector3d b = c.Unproject({40.0 - 0.5, 28.0 - 0.5}, 0.45);
  const Eigen::Isometry3d T = CameraPose(0.0);
  HandleTruth h;
  h.found = true;
  h.box.center_m = T * Eigen::Vector3d(0.5 * (a.x() + b.x()), 0.5 * (a.y() + b.y()), 0.475);
  h.box.axes << 0, -1, 0,  //
      0, 0, 1,             //
      -1, 0, 0;
  h.box.size_m = {b.x() - a.x(), b.y() - a.y(), 0.05};
  scan.gt.handle = h;
  return scan;
}

}  // namespace armeye::daemon::testing
