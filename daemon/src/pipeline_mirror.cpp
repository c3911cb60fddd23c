#include <chrono>

#include "armeye/daemon/pipeline.hpp"

namespace armeye::daemon {
namespace {

std::int64_t MonotonicNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

MirrorJointBus::MirrorJointBus(std::vector<std::string> names, std::vector<double> initial_rad)
    : names_(std::move(names)),
      position_rad_(initial_rad.empty() ? std::vector<double>(names_.size(), 0.0) : initial_rad),
      last_rad_(position_rad_),
      fault_(names_.size()) {}

Status MirrorJointBus::Open() {
  std::lock_guard<std::mutex> lock(mutex_);
  open_ = true;
  return Status::Ok();
}

Status MirrorJointBus::Enable() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!open_) return Status::Error("mirror joints: Enable before Open");
  for (std::size_t i = 0; i < names_.size(); ++i) {
    if (!fault_[i].empty()) return Status::Error("joint " + names_[i] + ": " + fault_[i]);
  }
  enabled_ = true;
  return Status::Ok();
}

Status MirrorJointBus::Disable() {
  std::lock_guard<std::mutex> lock(mutex_);
  enabled_ = false;
  return Status::Ok();
}

Status MirrorJointBus::ResetFaults() {
  std::lock_guard<std::mutex> lock(mutex_);
  for (std::string& f : fault_) f.clear();
  return Status::Ok();
}

Status MirrorJointBus::Read(std::vector<JointState>* states) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!open_) return Status::Error("mirror joints: Read before Open");
  const std::int64_t now = MonotonicNs();
  const double dt = last_read_ns_ > 0 ? (now - last_read_ns_) * 1e-9 : 0.0;
  last_read_ns_ = now;
  states->resize(names_.size());
  Status status = Status::Ok();
  for (std::size_t i = 0; i < names_.size(); ++i) {
    JointState& s = (*states)[i];
    s.position_rad = position_rad_[i];
    s.velocity_rad_s = dt > 0 ? (position_rad_[i] - last_rad_[i]) / dt : 0.0;
    s.enabled = enabled_ && fault_[i].empty();
    s.fault = !fault_[i].empty();
    s.fault_text = fault_[i];
    s.stamp_ns = now;
    if (s.fault && status.ok()) status = Status::Error("joint " + names_[i] + ": " + fault_[i]);
  }
  last_rad_ = position_rad_;
  return status;
}

Status MirrorJointBus::Write(const std::vector<double>& target_position_rad) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (target_position_rad.size() != names_.size()) {
    return Status::Error("mirror joints: " + std::to_string(target_position_rad.size()) +
                         " targets for " + std::to_string(names_.size()) + " joints");
  }
  if (!enabled_) return Status::Error("mirror joints: Write while disabled");
  position_rad_ = target_position_rad;
  return Status::Ok();
}

void MirrorJointBus::Close() {
  std::lock_guard<std::mutex> lock(mutex_);
  open_ = false;
  enabled_ = false;
}

void MirrorJointBus::InjectFault(std::size_t joint, std::string text) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (joint >= fault_.size()) return;
  fault_[joint] = std::move(text);
  enabled_ = false;
}

}  // namespace armeye::daemon
