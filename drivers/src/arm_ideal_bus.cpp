#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "armeye/drivers/arm_clock.hpp"
#include "armeye/drivers/arm_ideal_bus.hpp"

namespace armeye {

IdealJointBus::IdealJointBus(std::vector<std::string> names, std::vector<JointLimits> limits,
                             std::vector<double> initial_rad)
    : names_(std::move(names)), limits_(std::move(limits)) {
  if (names_.size() != limits_.size() || names_.empty())
    throw std::invalid_argument(
        "ideal joints: names and limits must be non-empty and equal in size");
  if (!initial_rad.empty() && initial_rad.size() != names_.size())
    throw std::invalid_argument("ideal joints: initial_rad has " +
                                std::to_string(initial_rad.size()) + " entries, expected " +
                                std::to_string(names_.size()));
  q_.assign(names_.size(), 0.0);
  for (std::size_t i = 0; i < q_.size(); ++i) {
    if (!initial_rad.empty()) q_[i] = initial_rad[i];
    q_[i] = std::clamp(q_[i], limits_[i].min_position, limits_[i].max_position);
  }
  v_.assign(q_.size(), 0.0);
  v_meas_ = v_;
  target_ = q_;
  frozen_q_ = q_;
  frozen_.assign(q_.size(), false);
  fault_.assign(q_.size(), std::string());
}

Status IdealJointBus::Open() {
  std::lock_guard<std::mutex> lock(mu_);
  open_ = true;
  last_ns_ = MonotonicNowNs();
  return Status::Ok();
}

Status IdealJointBus::Enable() {
  std::lock_guard<std::mutex> lock(mu_);
  if (!open_) return Status::Error("ideal joints: Enable before Open");
  for (std::size_t i = 0; i < fault_.size(); ++i)
    if (!fault_[i].empty())
      return Status::Error("ideal joints: joint " + names_[i] + " faulted: " + fault_[i]);
  Integrate(MonotonicNowNs());
  target_ = q_;
  enabled_ = true;
  return Status::Ok();
}

Status IdealJointBus::Disable() {
  std::lock_guard<std::mutex> lock(mu_);
  Integrate(MonotonicNowNs());
  enabled_ = false;  // power off: joints stop where they are (brakes)
  std::fill(v_.begin(), v_.end(), 0.0);
  std::fill(v_meas_.begin(), v_meas_.end(), 0.0);
  target_ = q_;
  return Status::Ok();
}

Status IdealJointBus::ResetFaults() {
  std::lock_guard<std::mutex> lock(mu_);
  std::fill(fault_.begin(), fault_.end(), std::string());
  return Status::Ok();
}

void IdealJointBus::Integrate(std::int64_t now_ns) {
  const double dt = std::max(0.0, static_cast<double>(now_ns - last_ns_) * 1e-9);
  last_ns_ = now_ns;
  if (!enabled_) std::fill(v_meas_.begin(), v_meas_.end(), 0.0);
  if (!enabled_ || dt <= 0.0) return;
  // Sub-steps of at most 1 ms: position control with velocity and acceleration limits that
  // brakes in time to stop at the target.
  const int steps = std::max(1, static_cast<int>(std::ceil(dt / 1e-3)));
  const double h = dt / steps;
  const std::vector<double> q_before = q_;
  for (int k = 0; k < steps; ++k) {
    for (std::size_t i = 0; i < q_.size(); ++i) {
      const JointLimits& l = limits_[i];
      const double e = target_[i] - q_[i];
      double v_want = std::copysign(std::min(std::abs(e) / h, l.max_velocity), e);
      const double v_brake = std::sqrt(2.0 * l.max_acceleration * std::abs(e));
      if (std::abs(v_want) > v_brake) v_want = std::copysign(v_brake, e);
      const double dv = std::clamp(v_want - v_[i], -l.max_acceleration * h, l.max_acceleration * h);
      v_[i] += dv;
      double step = v_[i] * h;
      if ((e > 0 && step > e) || (e < 0 && step < e) || e == 0.0) {  // arrive exactly
        step = e;
        v_[i] = step / h;
      }
      q_[i] = std::clamp(q_[i] + step, l.min_position, l.max_position);
    }
  }
  // What an encoder-based velocity shows: the mean over the interval since the last reading.
  for (std::size_t i = 0; i < q_.size(); ++i) v_meas_[i] = (q_[i] - q_before[i]) / dt;
}

Status IdealJointBus::Read(std::vector<JointState>* states) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!open_) return Status::Error("ideal joints: Read before Open");
  const std::int64_t now = MonotonicNowNs();
  Integrate(now);
  states->resize(q_.size());
  Status st;
  for (std::size_t i = 0; i < q_.size(); ++i) {
    JointState& s = (*states)[i];
    if (!frozen_[i]) frozen_q_[i] = q_[i];
    s.position_rad = frozen_[i] ? frozen_q_[i] : q_[i];
    s.velocity_rad_s = frozen_[i] ? 0.0 : v_meas_[i];
    s.enabled = enabled_ && fault_[i].empty();
    s.fault = !fault_[i].empty();
    s.fault_text = fault_[i];
    s.stamp_ns = now;
    if (s.fault && st.ok()) st = Status::Error("joint " + names_[i] + ": " + fault_[i]);
  }
  return st;
}

Status IdealJointBus::Write(const std::vector<double>& target) {
  std::lock_guard<std::mutex> lock(mu_);
  if (target.size() != q_.size())
    return Status::Error("ideal joints: " + std::to_string(target.size()) + " targets for " +
                         std::to_string(q_.size()) + " joints");
  if (!enabled_) return Status::Error("ideal joints: Write while disabled");
  for (std::size_t i = 0; i < q_.size(); ++i) {
    if (!fault_[i].empty())
      return Status::Error("ideal joints: joint " + names_[i] + " faulted: " + fault_[i]);
    if (!std::isfinite(target[i]))
      return Status::Error("ideal joints: joint " + names_[i] + ": non-finite target");
    target_[i] = std::clamp(target[i], limits_[i].min_position, limits_[i].max_position);
  }
  return Status::Ok();
}

void IdealJointBus::Close() {
  std::lock_guard<std::mutex> lock(mu_);
  enabled_ = false;
  open_ = false;
}

void IdealJointBus::InjectFault(std::size_t index, const std::string& text) {
  std::lock_guard<std::mutex> lock(mu_);
  fault_.at(index) = text;
  if (!text.empty()) {
    Integrate(MonotonicNowNs());
    enabled_ = false;  // a faulted drive drops its power stage
    std::fill(v_.begin(), v_.end(), 0.0);
    std::fill(v_meas_.begin(), v_meas_.end(), 0.0);
    target_ = q_;
  }
}

void IdealJointBus::FreezeEncoder(std::size_t index, bool frozen) {
  std::lock_guard<std::mutex> lock(mu_);
  frozen_.at(index) = frozen;
}

std::vector<double> IdealJointBus::TruePositions() const {
  std::lock_guard<std::mutex> lock(mu_);
  return q_;
}

}  // namespace armeye
