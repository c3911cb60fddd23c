#include <cmath>
#include <stdexcept>

#include "armeye/drivers/scanner.hpp"

namespace armeye {

bool LineScanOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (poses < 1 || poses > 1000) return fail("scanner.poses must be in [1, 1000]");
  if (!(spacing_m > 0.0) || spacing_m > 1.0) return fail("scanner.spacing_m must be in (0, 1]");
  if (reference < -1 || reference >= poses)
    return fail("scanner.reference must be -1 (middle) or an index below scanner.poses");
  if (direction_base && (!direction_base->allFinite() || direction_base->head<2>().norm() < 1e-9))
    return fail("scanner.direction must be a finite, non-vertical vector");
  return true;
}

ScanPlan PlanLineScan(const Eigen::Isometry3d& T_ref, const LineScanOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw std::invalid_argument(why);
  Eigen::Vector3d dir = o.direction_base ? *o.direction_base : T_ref.linear().col(0);
  dir.z() = 0.0;  // horizontal
  if (dir.norm() < 1e-9)
    throw std::invalid_argument(
        "scanner: the reference camera's x axis is vertical; give scanner.direction");
  dir.normalize();
  ScanPlan plan;
  plan.reference = o.reference < 0 ? o.poses / 2 : o.reference;
  for (int i = 0; i < o.poses; ++i) {
    Eigen::Isometry3d T = T_ref;
    T.translation() += (i - plan.reference) * o.spacing_m * dir;
    plan.T_base_camera.push_back(T);
  }
  return plan;
}

Eigen::Isometry3d LookAt(const Eigen::Vector3d& p, const Eigen::Vector3d& target) {
  const Eigen::Vector3d d = target - p;
  if (!(d.norm() > 1e-9)) throw std::invalid_argument("look-at: position and target coincide");
  const Eigen::Vector3d z = d.normalized();
  const Eigen::Vector3d x_raw = z.cross(Eigen::Vector3d::UnitZ());
  if (x_raw.norm() < 1e-6) throw std::invalid_argument("look-at: the view is vertical");
  const Eigen::Vector3d x = x_raw.normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = z;
  T.translation() = p;
  return T;
}

const char* ScanEventName(ScanProgress::Event e) {
  switch (e) {
    case ScanProgress::Event::kPlanned:
      return "planned";
    case ScanProgress::Event::kMoving:
      return "moving";
    case ScanProgress::Event::kSettled:
      return "settled";
    case ScanProgress::Event::kCaptured:
      return "captured";
    case ScanProgress::Event::kAborted:
      return "aborted";
    case ScanProgress::Event::kDone:
      break;
  }
  return "done";
}

bool ScannerOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (!ik.IsValid(error)) return false;
  if (!(settle_timeout_s > 0.0)) return fail("scanner.settle_timeout_s must be > 0");
  if (!(capture_timeout_s > 0.0)) return fail("scanner.capture_timeout_s must be > 0");
  if (!(max_stamp_offset_s > 0.0)) return fail("scanner.max_stamp_offset_s must be > 0");
  if (!(max_capture_velocity_rad_s > 0.0)) return fail("scanner.max_capture_velocity must be > 0");
  if (!(max_joint_step_rad > 0.0)) return fail("scanner.max_joint_step must be > 0");
  if (!(max_orientation_error_rad >= 0.0))
    return fail("scanner.max_orientation_error must be >= 0");
  if (!(depth_unit_m > 0.0)) return fail("scanner.depth_unit_m must be > 0");
  return true;
}

}  // namespace armeye
