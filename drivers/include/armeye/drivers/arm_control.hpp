// The arm's control cycle: a thread that, at a fixed rate (default 250 Hz), reads every joint,
// records the readings, samples the active joint trajectory, passes the setpoint through the
// limiter and writes it. It detects when a move has settled, latches faults (a bus error, a
// following error) into a safe stop, and measures its own timing jitter.
//
// Inputs: a JointBus that is open and enabled, the joint limits (same order as the bus).
// Outputs: joint readings with CLOCK_MONOTONIC stamps (latest, and the one nearest a given time
// from a bounded history), settle/fault status, timing statistics.
//
// The building blocks (JointLimiter, JointTrajectory, SettleDetector, JointHistory) are pure and
// used by the loop; they are public so that they can be tested and reused.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "armeye/drivers/joints.hpp"
#include "armeye/drivers/kinematics.hpp"
#include "armeye/drivers/status.hpp"

namespace armeye {

/// Enforces position, velocity and acceleration limits on a stream of setpoints, one per
/// control period: each output is the closest point to the request that stays inside
/// [min, max], moves at most max_velocity * dt from the previous output and changes the
/// velocity by at most max_acceleration * dt. Not thread-safe.
class JointLimiter {
 public:
  JointLimiter(std::vector<JointLimits> limits, double period_s);
  /// Restarts from positions q at rest (clamped into the position limits).
  void Reset(const std::vector<double>& q);
  /// The limited setpoint for this period; requested.size() must equal the joint count.
  const std::vector<double>& Limit(const std::vector<double>& requested);
  const std::vector<double>& last() const { return q_; }
  /// True when the last Limit() changed the request (a limit was active).
  bool limited() const { return limited_; }

 private:
  std::vector<JointLimits> limits_;
  double dt_;
  std::vector<double> q_, v_;
  bool limited_ = false;
};

/// A straight line in joint space, q(t) = q0 + s(t) (q1 - q0), with a trapezoidal (or
/// triangular) profile s(t) that is as fast as the most constrained joint allows: every joint
/// stays within its velocity and acceleration limits and all arrive together.
class JointTrajectory {
 public:
  JointTrajectory() = default;
  /// Throws std::invalid_argument when the sizes differ or a limit is invalid.
  JointTrajectory(std::vector<double> q0, std::vector<double> q1,
                  const std::vector<JointLimits>& limits);
  double duration_s() const { return duration_s_; }
  const std::vector<double>& goal() const { return q1_; }
  /// Positions (and velocities, when non-null) at t seconds after the start; clamps t.
  std::vector<double> Sample(double t_s, std::vector<double>* velocity = nullptr) const;

 private:
  std::vector<double> q0_, q1_;
  double s_v_ = 0.0, s_a_ = 0.0;  // path velocity and acceleration (1/s, 1/s^2)
  double t_acc_ = 0.0, duration_s_ = 0.0;
};

/// "Settled": every joint within position_tolerance of the goal and slower than
/// velocity_tolerance for `cycles` consecutive control cycles.
struct SettleOptions {
  double position_tolerance_rad = 5e-4;
  double velocity_tolerance_rad_s = 5e-3;
  int cycles = 25;  ///< 0.1 s at 250 Hz
  double timeout_s = 10.0;

  bool IsValid(std::string* error) const;
};

class SettleDetector {
 public:
  explicit SettleDetector(SettleOptions options = {}) : options_(options) {}
  void Reset() { count_ = 0; }
  /// Feeds one cycle's readings; returns true once settled (and stays true while it holds).
  bool Update(const std::vector<double>& goal, const std::vector<JointState>& states);
  int consecutive() const { return count_; }

 private:
  SettleOptions options_;
  int count_ = 0;
};

/// One control cycle's readings.
struct JointSample {
  std::int64_t stamp_ns = 0;  ///< CLOCK_MONOTONIC time of the reading
  std::vector<double> position_rad;
  std::vector<double> velocity_rad_s;
};

/// A bounded, time-ordered history of samples. Not thread-safe.
class JointHistory {
 public:
  explicit JointHistory(std::size_t capacity) : capacity_(capacity) {}
  void Push(JointSample sample);
  /// The sample whose stamp is nearest to stamp_ns; false when empty.
  bool Nearest(std::int64_t stamp_ns, JointSample* out) const;
  /// The last sample at or before stamp_ns and the first after it; false unless both exist.
  bool Around(std::int64_t stamp_ns, JointSample* before, JointSample* after) const;
  std::size_t size() const { return samples_.size(); }

 private:
  std::size_t capacity_;
  std::deque<JointSample> samples_;
};

/// Timing of the control cycle. Latency = actual wake-up minus scheduled wake-up; period error
/// = |actual period - nominal period|.
struct ControlTiming {
  double rate_hz = 0.0;
  std::int64_t cycles = 0;
  std::int64_t overruns = 0;  ///< cycles that woke more than one period late
  double latency_mean_us = 0.0, latency_p99_us = 0.0, latency_max_us = 0.0;
  double period_error_mean_us = 0.0, period_error_p99_us = 0.0, period_error_max_us = 0.0;
  double io_max_us = 0.0;  ///< longest Read + Write
  bool realtime = false;   ///< SCHED_FIFO was granted
};

struct ControlOptions {
  double rate_hz = 250.0;
  double history_s = 5.0;  ///< how far back encoder readings can be looked up
  /// A joint further than this from its setpoint is a fault (stuck encoder, blocked joint).
  double max_following_error_rad = 0.1;
  int realtime_priority = 0;  ///< SCHED_FIFO priority when > 0 (best effort, reported)
  SettleOptions settle;

  bool IsValid(std::string* error) const;
};

/// The control thread. All public methods are thread-safe; the bus is used only by the thread
/// between Start() and Stop().
class ControlLoop {
 public:
  using FaultCallback = std::function<void(const std::string& message)>;

  /// bus must outlive the loop; limits are in bus order. Throws std::invalid_argument on bad
  /// options or a size mismatch.
  ControlLoop(JointBus* bus, std::vector<JointLimits> limits, ControlOptions options);
  ~ControlLoop();
  ControlLoop(const ControlLoop&) = delete;
  ControlLoop& operator=(const ControlLoop&) = delete;

  /// Reads the joints once (the bus must be open and enabled), holds them as setpoint and
  /// starts the thread. Error when the first read fails or a joint is outside its limits.
  Status Start();
  /// Stops the thread (holding the last setpoint). Idempotent.
  void Stop();
  bool running() const { return running_.load(); }

  /// Starts a move to q_goal (bus order). Error, without moving, when q_goal is outside the
  /// limits, has the wrong size, or the loop is faulted or not running.
  Status MoveTo(const std::vector<double>& q_goal);
  /// Blocks until the current move has settled (SettleOptions), a fault, timeout_s, or *cancel.
  /// On success *settled_ns (if non-null) is the stamp of the cycle that declared it settled.
  Status WaitSettled(double timeout_s, const std::atomic<bool>* cancel,
                     std::int64_t* settled_ns = nullptr);
  /// Latest readings; false before the first cycle.
  bool Latest(JointSample* out) const;
  /// Readings nearest in time to stamp_ns, and how far off they are (ns) in *offset_ns.
  bool Nearest(std::int64_t stamp_ns, JointSample* out, std::int64_t* offset_ns = nullptr) const;
  /// The readings just before and just after stamp_ns; false unless both are in the history.
  bool Around(std::int64_t stamp_ns, JointSample* before, JointSample* after) const;
  /// Ok, or the latched fault.
  Status fault() const;
  /// Clears a latched fault: ResetFaults + Enable on the bus, setpoint = measured positions.
  Status Recover(double timeout_s = 2.0);
  ControlTiming timing() const;
  void SetFaultCallback(FaultCallback cb);
  const ControlOptions& options() const { return options_; }

 private:
  void Run();
  void LatchFault(const std::string& message);  // called with mu_ held

  JointBus* bus_;
  std::vector<JointLimits> limits_;
  ControlOptions options_;
  double period_s_;

  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::thread thread_;
  std::atomic<bool> running_{false};
  std::atomic<bool> stop_{false};
  bool recover_requested_ = false;
  Status recover_result_;
  std::uint64_t recover_done_ = 0;

  JointLimiter limiter_;
  JointTrajectory trajectory_;
  bool moving_ = false;
  std::int64_t move_start_ns_ = 0;
  std::uint64_t move_id_ = 0;
  std::vector<double> goal_;
  SettleDetector settle_;
  bool settled_ = true;
  std::uint64_t settled_move_id_ = 0;
  std::int64_t settled_ns_ = 0;
  Status fault_;
  FaultCallback fault_cb_;
  JointHistory history_;
  JointSample latest_;
  bool have_latest_ = false;

  // Timing (thread-only until copied under mu_).
  std::vector<std::uint32_t> latency_hist_, period_hist_;  // 1 us bins
  ControlTiming timing_;
  double latency_sum_us_ = 0.0, period_sum_us_ = 0.0;
};

}  // namespace armeye
