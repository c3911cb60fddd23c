#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <sstream>
#include <stdexcept>

#include "armeye/drivers/arm_clock.hpp"
#include "armeye/drivers/arm_control.hpp"

namespace armeye {

namespace {

constexpr std::size_t kHistogramBins = 20001;  // 1 us bins, last = 20 ms and more

void SleepUntil(std::int64_t t_ns) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(t_ns / 1000000000LL);
  ts.tv_nsec = static_cast<long>(t_ns % 1000000000LL);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

double Percentile(const std::vector<std::uint32_t>& hist, std::int64_t n, double p) {
  if (n <= 0) return 0.0;
  const auto want = static_cast<std::int64_t>(std::ceil(p * static_cast<double>(n)));
  std::int64_t acc = 0;
  for (std::size_t i = 0; i < hist.size(); ++i) {
    acc += hist[i];
    if (acc >= want) return static_cast<double>(i);
  }
  return static_cast<double>(hist.size() - 1);
}

void AddToHistogram(std::vector<std::uint32_t>* hist, double us) {
  const auto bin = static_cast<std::size_t>(std::clamp(us, 0.0, double(kHistogramBins - 1)));
  ++(*hist)[bin];
}

}  // namespace

bool ControlOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (!(rate_hz >= 1.0 && rate_hz <= 10000.0)) return fail("control.rate_hz must be in [1, 10000]");
  if (!(history_s > 0.0)) return fail("control.history_s must be > 0");
  if (!(max_following_error_rad > 0.0)) return fail("control.max_following_error_rad must be > 0");
  if (realtime_priority < 0 || realtime_priority > 99)
    return fail("control.realtime_priority must be in [0, 99]");
  return settle.IsValid(error);
}

ControlLoop::ControlLoop(JointBus* bus, std::vector<JointLimits> limits, ControlOptions options)
    : bus_(bus),
      limits_(std::move(limits)),
      options_(options),
      period_s_(1.0 / options.rate_hz),
      limiter_(limits_, 1.0 / options.rate_hz),
      settle_(options.settle),
      history_(static_cast<std::size_t>(std::ceil(options.history_s * options.rate_hz)) + 1) {
  std::string why;
  if (!options_.IsValid(&why)) throw std::invalid_argument(why);
  if (!bus_) throw std::invalid_argument("control: no joint bus");
  if (bus_->size() != limits_.size())
    throw std::invalid_argument("control: the bus has " + std::to_string(bus_->size()) +
                                " joints, the limits " + std::to_string(limits_.size()));
  latency_hist_.assign(kHistogramBins, 0);
  period_hist_.assign(kHistogramBins, 0);
  timing_.rate_hz = options_.rate_hz;
}

ControlLoop::~ControlLoop() {
  Stop();
}

Status ControlLoop::Start() {
  if (running_.load()) return Status::Ok();
  std::vector<JointState> states;
  Status st = bus_->Read(&states);
  if (!st) return Status::Error("control: first joint read failed: " + st.message());
  if (states.size() != limits_.size())
    return Status::Error("control: the bus returned " + std::to_string(states.size()) +
                         " joint states, expected " + std::to_string(limits_.size()));
  std::vector<double> q(states.size());
  const auto& names = bus_->names();
  for (std::size_t i = 0; i < states.size(); ++i) {
    q[i] = states[i].position_rad;
    if (!std::isfinite(q[i]) || !limits_[i].Contains(q[i])) {
      std::ostringstream s;
      s << "control: joint " << (i < names.size() ? names[i] : std::to_string(i)) << " is at "
        << q[i] << " rad, outside its limits [" << limits_[i].min_position << ", "
        << limits_[i].max_position << "]; move it back by hand";
      return Status::Error(s.str());
    }
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    limiter_.Reset(q);
    goal_ = q;
    moving_ = false;
    settled_ = true;
    fault_ = Status::Ok();
    latest_ = {MonotonicNowNs(), q, std::vector<double>(q.size(), 0.0)};
    for (std::size_t i = 0; i < q.size(); ++i) latest_.velocity_rad_s[i] = states[i].velocity_rad_s;
    have_latest_ = true;
    history_.Push(latest_);
  }
  stop_ = false;
  running_ = true;
  thread_ = std::thread([this] { Run(); });
  return Status::Ok();
}

void ControlLoop::Stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  running_ = false;
  cv_.notify_all();
}

void ControlLoop::LatchFault(const std::string& message) {
  if (!fault_.ok()) return;
  fault_ = Status::Error(message);
  moving_ = false;
}

void ControlLoop::Run() {
  if (options_.realtime_priority > 0) {
    sched_param sp{};
    sp.sched_priority = options_.realtime_priority;
    const bool rt = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0;
    std::lock_guard<std::mutex> lock(mu_);
    timing_.realtime = rt;
  }
  const auto period_ns = static_cast<std::int64_t>(std::llround(period_s_ * 1e9));
  std::int64_t next = MonotonicNowNs() + period_ns;
  std::int64_t prev_wake = 0;
  std::vector<JointState> states;
  const std::vector<std::string>& names = bus_->names();
  auto joint_name = [&](std::size_t i) { return i < names.size() ? names[i] : std::to_string(i); };
  while (!stop_.load()) {
    SleepUntil(next);
    const std::int64_t wake = MonotonicNowNs();
    const double latency_us = static_cast<double>(wake - next) * 1e-3;
    const double period_err_us =
        prev_wake ? std::abs(static_cast<double>(wake - prev_wake - period_ns)) * 1e-3 : 0.0;

    // Reading, recovering and writing talk to the bus: outside the lock.
    bool recover = false;
    bool faulted = false;
    {
      std::lock_guard<std::mutex> lock(mu_);
      recover = recover_requested_;
      faulted = !fault_.ok();
    }
    Status recover_status;
    if (recover) {
      recover_status = bus_->ResetFaults();
      if (recover_status) recover_status = bus_->Enable();
    }
    const Status read = bus_->Read(&states);
    std::string fault_message;
    std::vector<double> setpoint;
    bool write = false;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (recover) {
        if (recover_status && read && states.size() == limits_.size()) {
          std::vector<double> q(states.size());
          for (std::size_t i = 0; i < q.size(); ++i) q[i] = states[i].position_rad;
          fault_ = Status::Ok();
          limiter_.Reset(q);
          goal_ = q;
          moving_ = false;
          settled_ = true;
          faulted = false;
        } else if (recover_status) {
          recover_status =
              Status::Error(read ? "joint read returned the wrong size" : read.message());
        }
        recover_result_ = recover_status;
        recover_requested_ = false;
        ++recover_done_;
      }
      if (!read) {
        fault_message = read.message();
      } else if (states.size() != limits_.size()) {
        fault_message = "joint bus returned " + std::to_string(states.size()) + " states";
      } else {
        JointSample s;
        s.stamp_ns = states[0].stamp_ns > 0 ? states[0].stamp_ns : wake;
        for (const JointState& js : states) s.stamp_ns = std::max(s.stamp_ns, js.stamp_ns);
        s.position_rad.resize(states.size());
        s.velocity_rad_s.resize(states.size());
        for (std::size_t i = 0; i < states.size(); ++i) {
          s.position_rad[i] = states[i].position_rad;
          s.velocity_rad_s[i] = states[i].velocity_rad_s;
          if (states[i].fault && fault_message.empty())
            fault_message = "joint " + joint_name(i) + ": " +
                            (states[i].fault_text.empty() ? "fault" : states[i].fault_text);
        }
        latest_ = s;
        have_latest_ = true;
        history_.Push(std::move(s));
      }
      if (fault_message.empty() && fault_.ok() && !faulted) {
        // Following error against the setpoint of the previous cycle.
        const std::vector<double>& prev = limiter_.last();
        for (std::size_t i = 0; i < states.size(); ++i) {
          const double err = std::abs(states[i].position_rad - prev[i]);
          if (err > options_.max_following_error_rad) {
            std::ostringstream m;
            m << "joint " << joint_name(i) << ": following error " << err << " rad exceeds "
              << options_.max_following_error_rad << " rad (blocked joint or stuck encoder)";
            fault_message = m.str();
            break;
          }
        }
      }
      if (!fault_message.empty() && fault_.ok()) {
        LatchFault(fault_message);
        faulted = true;
      } else {
        fault_message.clear();  // already latched: report once
      }
      if (fault_.ok()) {
        std::vector<double> request = goal_;
        if (moving_) {
          const double t = static_cast<double>(wake - move_start_ns_) * 1e-9;
          request = trajectory_.Sample(t);
          if (t >= trajectory_.duration_s()) moving_ = false;
        }
        setpoint = limiter_.Limit(request);
        write = true;
        if (!moving_ && !settled_ && settle_.Update(goal_, states)) {
          settled_ = true;
          settled_move_id_ = move_id_;
          settled_ns_ = latest_.stamp_ns;
        }
      }
      ++timing_.cycles;
      if (latency_us > period_s_ * 1e6) ++timing_.overruns;
      AddToHistogram(&latency_hist_, latency_us);
      latency_sum_us_ += latency_us;
      timing_.latency_max_us = std::max(timing_.latency_max_us, latency_us);
      if (prev_wake) {
        AddToHistogram(&period_hist_, period_err_us);
        period_sum_us_ += period_err_us;
        timing_.period_error_max_us = std::max(timing_.period_error_max_us, period_err_us);
      }
    }
    if (write) {
      const Status w = bus_->Write(setpoint);
      if (!w) {
        std::lock_guard<std::mutex> lock(mu_);
        if (fault_.ok()) {
          LatchFault(w.message());
          fault_message = w.message();
        }
      }
    }
    if (!fault_message.empty()) {
      bus_->Disable();  // safe stop: hold, then power off
      FaultCallback cb;
      {
        std::lock_guard<std::mutex> lock(mu_);
        cb = fault_cb_;
      }
      if (cb) cb(fault_message);
    }
    const double io_us = static_cast<double>(MonotonicNowNs() - wake) * 1e-3;
    {
      std::lock_guard<std::mutex> lock(mu_);
      timing_.io_max_us = std::max(timing_.io_max_us, io_us);
    }
    cv_.notify_all();
    prev_wake = wake;
    next += period_ns;
    const std::int64_t now = MonotonicNowNs();
    if (next < now) next += ((now - next) / period_ns + 1) * period_ns;  // skip missed cycles
  }
}

Status ControlLoop::MoveTo(const std::vector<double>& q_goal) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!running_.load()) return Status::Error("control: not running");
  if (!fault_.ok()) return Status::Error("control: faulted: " + fault_.message());
  if (q_goal.size() != limits_.size())
    return Status::Error("control: goal has " + std::to_string(q_goal.size()) +
                         " joints, expected " + std::to_string(limits_.size()));
  const std::vector<std::string>& names = bus_->names();
  for (std::size_t i = 0; i < q_goal.size(); ++i) {
    if (!std::isfinite(q_goal[i]) || !limits_[i].Contains(q_goal[i])) {
      std::ostringstream s;
      s << "control: goal of joint " << (i < names.size() ? names[i] : std::to_string(i)) << " ("
        << q_goal[i] << " rad) is outside its limits [" << limits_[i].min_position << ", "
        << limits_[i].max_position << "]";
      return Status::Error(s.str());
    }
  }
  trajectory_ = JointTrajectory(limiter_.last(), q_goal, limits_);
  goal_ = q_goal;
  move_start_ns_ = MonotonicNowNs();
  moving_ = true;
  settled_ = false;
  settle_.Reset();
  ++move_id_;
  return Status::Ok();
}

Status ControlLoop::WaitSettled(double timeout_s, const std::atomic<bool>* cancel,
                                std::int64_t* settled_ns) {
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::nanoseconds(static_cast<std::int64_t>(timeout_s * 1e9));
  std::unique_lock<std::mutex> lock(mu_);
  const std::uint64_t id = move_id_;
  while (true) {
    if (!fault_.ok()) return fault_;
    if (settled_ && settled_move_id_ == id) {
      if (settled_ns) *settled_ns = settled_ns_;
      return Status::Ok();
    }
    if (id == 0 && settled_) {  // no move was ever commanded: holding
      if (settled_ns) *settled_ns = latest_.stamp_ns;
      return Status::Ok();
    }
    if (cancel && cancel->load()) return Status::Error("cancelled while waiting for the arm");
    if (!running_.load()) return Status::Error("control: stopped while waiting for the arm");
    if (std::chrono::steady_clock::now() >= deadline) {
      std::ostringstream s;
      s << "arm did not settle within " << timeout_s << " s";
      const std::vector<std::string>& names = bus_->names();
      double worst = -1.0;
      std::size_t wi = 0;
      for (std::size_t i = 0; i < goal_.size() && i < latest_.position_rad.size(); ++i) {
        const double e = std::abs(latest_.position_rad[i] - goal_[i]);
        if (e > worst) worst = e, wi = i;
      }
      if (worst >= 0.0)
        s << " (joint " << (wi < names.size() ? names[wi] : std::to_string(wi)) << " is " << worst
          << " rad from its goal, " << latest_.velocity_rad_s[wi] << " rad/s"
          << (moving_ ? ", trajectory still running" : "") << ")";
      return Status::Error(s.str());
    }
    cv_.wait_for(lock, std::chrono::milliseconds(10));
  }
}

bool ControlLoop::Latest(JointSample* out) const {
  std::lock_guard<std::mutex> lock(mu_);
  if (!have_latest_) return false;
  *out = latest_;
  return true;
}

bool ControlLoop::Nearest(std::int64_t stamp_ns, JointSample* out, std::int64_t* offset_ns) const {
  std::lock_guard<std::mutex> lock(mu_);
  if (!history_.Nearest(stamp_ns, out)) return false;
  if (offset_ns) *offset_ns = out->stamp_ns - stamp_ns;
  return true;
}

bool ControlLoop::Around(std::int64_t stamp_ns, JointSample* before, JointSample* after) const {
  std::lock_guard<std::mutex> lock(mu_);
  return history_.Around(stamp_ns, before, after);
}

Status ControlLoop::fault() const {
  std::lock_guard<std::mutex> lock(mu_);
  return fault_;
}

Status ControlLoop::Recover(double timeout_s) {
  std::unique_lock<std::mutex> lock(mu_);
  if (!running_.load()) return Status::Error("control: not running");
  if (fault_.ok()) return Status::Ok();
  recover_requested_ = true;
  const std::uint64_t done = recover_done_;
  if (!cv_.wait_for(lock, std::chrono::duration<double>(timeout_s),
                    [&] { return recover_done_ != done; }))
    return Status::Error("control: fault reset timed out");
  return recover_result_;
}

ControlTiming ControlLoop::timing() const {
  std::lock_guard<std::mutex> lock(mu_);
  ControlTiming t = timing_;
  const std::int64_t n = t.cycles;
  if (n > 0) {
    t.latency_mean_us = latency_sum_us_ / static_cast<double>(n);
    t.latency_p99_us = Percentile(latency_hist_, n, 0.99);
    if (n > 1) {
      t.period_error_mean_us = period_sum_us_ / static_cast<double>(n - 1);
      t.period_error_p99_us = Percentile(period_hist_, n - 1, 0.99);
    }
  }
  return t;
}

void ControlLoop::SetFaultCallback(FaultCallback cb) {
  std::lock_guard<std::mutex> lock(mu_);
  fault_cb_ = std::move(cb);
}

}  // namespace armeye
