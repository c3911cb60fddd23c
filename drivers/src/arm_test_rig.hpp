// Test-only helpers shared by the drivers' unit tests: a 5-axis arm like the thesis' with an
// end-effector camera, and a scriptable fake camera.
#pragma once

#include <algorithm>
#include <cmath>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "armeye/drivers/arm_clock.hpp"
#include "armeye/drivers/camera.hpp"
#include "armeye/drivers/kinematics.hpp"

namespace armeye::testing {

inline constexpr double kPi = 3.14159265358979323846;

/// Waist, shoulder, elbow, wrist pitch, wrist roll (standard DH, metres), camera looking
/// sideways off the roll axis: with the roll axis vertical the camera looks horizontally.
inline KinematicChain FiveAxisArm() {
  const char* names[] = {"waist", "shoulder", "elbow", "pitch", "roll"};
  const double a[] = {0, 0.254, 0.254, 0, 0};
  const double alpha[] = {kPi / 2, 0, 0, kPi / 2, 0};
  const double d[] = {0.254, 0, 0, 0, 0.05};
  const double offset[] = {0, kPi / 2, 0, kPi / 2, 0};
  const double lim_deg[] = {175, 110, 135, 120, 180};
  std::vector<DhJoint> j(5);
  for (int i = 0; i < 5; ++i) {
    j[i].name = names[i];
    j[i].a_m = a[i];
    j[i].alpha_rad = alpha[i];
    j[i].d_m = d[i];
    j[i].theta_offset_rad = offset[i];
    j[i].limits.min_position = -lim_deg[i] * kPi / 180;
    j[i].limits.max_position = lim_deg[i] * kPi / 180;
    j[i].limits.max_velocity = 1.0;
    j[i].limits.max_acceleration = 6.0;
  }
  Eigen::Isometry3d T_flange_camera = Eigen::Isometry3d::Identity();
  Eigen::Matrix3d R;
  R << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  T_flange_camera.linear() = R;
  T_flange_camera.translation() = Eigen::Vector3d(0.03, 0.0, 0.06);
  return KinematicChain(j, DhConvention::kStandard, Eigen::Isometry3d::Identity(), T_flange_camera);
}

/// A pose of FiveAxisArm with the roll axis vertical: the camera at about (0.35, 0, 0.33) m
/// looking along base +x, image upright.
inline std::vector<double> LevelCameraJoints() {
  return {0.0, -0.3, -1.5, -kPi + 1.8, 0.0};
}

/// A camera that delivers a frame at "now" each Grab, unless told otherwise.
class FakeCamera : public Camera {
 public:
  FakeCamera() {
    cal_.width = 32;
    cal_.height = 24;
    cal_.fx = cal_.fy = 50;
    cal_.cx = 15.5;
    cal_.cy = 11.5;
  }
  Status Open() override {
    open_ = true;
    return Status::Ok();
  }
  Status Grab(std::int64_t not_before_ns, double timeout_s, CameraFrame* f) override {
    if (!open_) return Status::Error("fake camera: not open");
    ++grabs;
    if (fail_after >= 0 && delivered >= fail_after) {
      std::ostringstream s;
      s << "fake camera: no frame within " << timeout_s << " s";
      return Status::Error(s.str());
    }
    *f = CameraFrame();
    f->image = cv::Mat(cal_.height, cal_.width, CV_8UC1, cv::Scalar(delivered * 10 % 256));
    f->stamp_ns = std::max(MonotonicNowNs(), not_before_ns) + stamp_offset_ns;
    f->sequence = static_cast<std::uint64_t>(delivered);
    if (with_truth) {
      f->gt_depth_m = cv::Mat(cal_.height, cal_.width, CV_32F, cv::Scalar(0.5f));
      f->gt_labels = cv::Mat(cal_.height, cal_.width, CV_16U, cv::Scalar(1));
    }
    ++delivered;
    return Status::Ok();
  }
  void Close() override { open_ = false; }
  const PinholeCamera& calibration() const override { return cal_; }
  std::string description() const override { return "fake camera 32x24"; }

  int fail_after = -1;  ///< >= 0: Grab fails once this many frames were delivered
  std::int64_t stamp_offset_ns = 0;
  bool with_truth = false;
  int delivered = 0, grabs = 0;

 private:
  PinholeCamera cal_;
  bool open_ = false;
};

}  // namespace armeye::testing
