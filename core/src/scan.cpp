#include "armeye/core/scan.hpp"

#include <limits>
#include <sstream>

namespace armeye {

std::pair<double, double> Scan::BaselineRangeM() const {
  if (frames.size() < 2) return {0.0, 0.0};
  const Eigen::Vector3d c_ref = ref().T_base_camera.translation();
  double lo = std::numeric_limits<double>::infinity(), hi = 0.0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    if (static_cast<int>(i) == reference) continue;
    const double d = (frames[i].T_base_camera.translation() - c_ref).norm();
    lo = std::min(lo, d);
    hi = std::max(hi, d);
  }
  return {lo, hi};
}

bool Scan::IsValid(std::string* error) const {
  std::ostringstream why;
  std::string cam_error;
  auto size_ok = [&](const cv::Mat& m) {
    return m.cols == camera.width && m.rows == camera.height;
  };
  if (!camera.IsValid(&cam_error)) {
    why << "camera: " << cam_error;
  } else if (!(depth_unit_m > 0.0)) {
    why << "depth_unit_m must be positive";
  } else if (frames.empty()) {
    why << "frames: a scan needs at least one frame";
  } else if (reference < 0 || reference >= static_cast<int>(frames.size())) {
    why << "reference: " << reference << " is out of range for " << frames.size() << " frames";
  } else {
    for (std::size_t i = 0; i < frames.size() && why.str().empty(); ++i) {
      const ScanFrame& f = frames[i];
      if (f.image.empty() || !size_ok(f.image)) {
        why << "frames[" << i << "].image: missing or not " << camera.width << "x" << camera.height;
      } else if (!f.gt_depth_m.empty() &&
                 (!size_ok(f.gt_depth_m) || f.gt_depth_m.type() != CV_32F)) {
        why << "frames[" << i << "].gt_depth: not a CV_32F " << camera.width << "x" << camera.height
            << " map";
      }
    }
    if (why.str().empty() && !appearance.empty() && !size_ok(appearance))
      why << "appearance: image size differs from camera";
    if (why.str().empty() && !gt.labels.empty() &&
        (!size_ok(gt.labels) || gt.labels.type() != CV_16U))
      why << "ground_truth.labels: not a uint16 map of the camera's size";
  }
  if (why.str().empty()) return true;
  if (error) *error = why.str();
  return false;
}

}  // namespace armeye
