// Pure building blocks of the control cycle: limiter, trajectory, settle detection, history.
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "armeye/drivers/arm_control.hpp"

namespace armeye {

JointLimiter::JointLimiter(std::vector<JointLimits> limits, double period_s)
    : limits_(std::move(limits)), dt_(period_s) {
  if (!(dt_ > 0.0)) throw std::invalid_argument("limiter: period must be positive");
  q_.assign(limits_.size(), 0.0);
  v_.assign(limits_.size(), 0.0);
}

void JointLimiter::Reset(const std::vector<double>& q) {
  if (q.size() != limits_.size())
    throw std::invalid_argument("limiter: expected " + std::to_string(limits_.size()) +
                                " positions, got " + std::to_string(q.size()));
  for (std::size_t i = 0; i < q.size(); ++i)
    q_[i] = std::clamp(q[i], limits_[i].min_position, limits_[i].max_position);
  std::fill(v_.begin(), v_.end(), 0.0);
  limited_ = false;
}

const std::vector<double>& JointLimiter::Limit(const std::vector<double>& requested) {
  if (requested.size() != limits_.size())
    throw std::invalid_argument("limiter: expected " + std::to_string(limits_.size()) +
                                " setpoints, got " + std::to_string(requested.size()));
  limited_ = false;
  for (std::size_t i = 0; i < requested.size(); ++i) {
    const JointLimits& l = limits_[i];
    double target = std::isfinite(requested[i]) ? requested[i] : q_[i];
    if (!std::isfinite(requested[i])) limited_ = true;
    const double clamped = std::clamp(target, l.min_position, l.max_position);
    if (clamped != target) limited_ = true;
    const double max_step = l.max_velocity * dt_;
    const double step = std::clamp(clamped - q_[i], -max_step, max_step);
    if (step != clamped - q_[i]) limited_ = true;
    v_[i] = step / dt_;
    q_[i] = std::clamp(q_[i] + step, l.min_position, l.max_position);
  }
  return q_;
}

JointTrajectory::JointTrajectory(std::vector<double> q0, std::vector<double> q1,
                                 const std::vector<JointLimits>& limits)
    : q0_(std::move(q0)), q1_(std::move(q1)) {
  if (q0_.size() != q1_.size() || q0_.size() != limits.size())
    throw std::invalid_argument("trajectory: start, goal and limits differ in size");
  // s in [0, 1]; joint i moves |d_i| s, so the path limits are min_i vmax_i/|d_i|, amax_i/|d_i|.
  s_v_ = std::numeric_limits<double>::infinity();
  s_a_ = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < q0_.size(); ++i) {
    std::string why;
    if (!limits[i].IsValid(&why)) throw std::invalid_argument("trajectory: " + why);
    const double d = std::abs(q1_[i] - q0_[i]);
    if (d <= 0.0) continue;
    s_v_ = std::min(s_v_, limits[i].max_velocity / d);
    s_a_ = std::min(s_a_, limits[i].max_acceleration / d);
  }
  if (!std::isfinite(s_v_)) {  // no motion
    duration_s_ = t_acc_ = 0.0;
    return;
  }
  if (s_v_ * s_v_ / s_a_ >= 1.0) {  // triangular: never reaches the velocity limit
    t_acc_ = std::sqrt(1.0 / s_a_);
    s_v_ = s_a_ * t_acc_;
    duration_s_ = 2.0 * t_acc_;
  } else {
    t_acc_ = s_v_ / s_a_;
    duration_s_ = 1.0 / s_v_ + t_acc_;
  }
}

std::vector<double> JointTrajectory::Sample(double t, std::vector<double>* velocity) const {
  double s = 1.0, ds = 0.0;
  if (duration_s_ > 0.0 && t < duration_s_) {
    t = std::max(t, 0.0);
    if (t < t_acc_) {
      s = 0.5 * s_a_ * t * t;
      ds = s_a_ * t;
    } else if (t <= duration_s_ - t_acc_) {
      s = 0.5 * s_a_ * t_acc_ * t_acc_ + s_v_ * (t - t_acc_);
      ds = s_v_;
    } else {
      const double r = duration_s_ - t;
      s = 1.0 - 0.5 * s_a_ * r * r;
      ds = s_a_ * r;
    }
  }
  std::vector<double> q(q0_.size());
  if (velocity) velocity->assign(q0_.size(), 0.0);
  for (std::size_t i = 0; i < q.size(); ++i) {
    const double d = q1_[i] - q0_[i];
    q[i] = s >= 1.0 ? q1_[i] : q0_[i] + s * d;
    if (velocity) (*velocity)[i] = ds * d;
  }
  return q;
}

bool SettleOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* why) {
    if (error) *error = why;
    return false;
  };
  if (!(position_tolerance_rad > 0.0)) return fail("settle.position_tolerance_rad must be > 0");
  if (!(velocity_tolerance_rad_s > 0.0)) return fail("settle.velocity_tolerance_rad_s must be > 0");
  if (cycles < 1) return fail("settle.cycles must be >= 1");
  if (!(timeout_s > 0.0)) return fail("settle.timeout_s must be > 0");
  return true;
}

bool SettleDetector::Update(const std::vector<double>& goal,
                            const std::vector<JointState>& states) {
  bool inside = goal.size() == states.size() && !states.empty();
  for (std::size_t i = 0; inside && i < states.size(); ++i) {
    const JointState& s = states[i];
    inside = !s.fault && std::abs(s.position_rad - goal[i]) <= options_.position_tolerance_rad &&
             std::abs(s.velocity_rad_s) <= options_.velocity_tolerance_rad_s;
  }
  count_ = inside ? count_ + 1 : 0;
  return count_ >= options_.cycles;
}

void JointHistory::Push(JointSample sample) {
  if (capacity_ == 0) return;
  // Readings arrive in time order; a stamp that goes backwards (clock or bus glitch) restarts
  // the history rather than breaking the search order.
  if (!samples_.empty() && sample.stamp_ns < samples_.back().stamp_ns) samples_.clear();
  samples_.push_back(std::move(sample));
  while (samples_.size() > capacity_) samples_.pop_front();
}

bool JointHistory::Nearest(std::int64_t stamp_ns, JointSample* out) const {
  if (samples_.empty()) return false;
  auto it = std::lower_bound(samples_.begin(), samples_.end(), stamp_ns,
                             [](const JointSample& s, std::int64_t t) { return s.stamp_ns < t; });
  if (it == samples_.end()) {
    --it;
  } else if (it != samples_.begin()) {
    auto prev = std::prev(it);
    if (stamp_ns - prev->stamp_ns <= it->stamp_ns - stamp_ns) it = prev;
  }
  *out = *it;
  return true;
}

bool JointHistory::Around(std::int64_t stamp_ns, JointSample* before, JointSample* after) const {
  auto it = std::upper_bound(samples_.begin(), samples_.end(), stamp_ns,
                             [](std::int64_t t, const JointSample& s) { return t < s.stamp_ns; });
  if (it == samples_.begin() || it == samples_.end()) return false;
  *after = *it;
  *before = *std::prev(it);
  return true;
}

}  // namespace armeye
