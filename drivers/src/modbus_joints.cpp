#include "armeye/drivers/modbus_joints.hpp"

#include <modbus.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <ctime>

#include "armeye/drivers/can_bus.hpp"

namespace armeye {

struct ModbusJointBus::Servo {
  modbus::ServoFeedback feedback;
  bool have_feedback = false;
  std::int64_t stamp_ns = 0;
  std::int32_t target = 0;
  std::uint16_t control = 0;
  std::string fault;
  bool unreachable = false;  ///< the last transaction failed after its retries
  std::int32_t stuck_reference = 0;
  std::int64_t stuck_since_ns = 0;
};

namespace {

constexpr std::int64_t kStuckEncoderNs = 250'000'000;
/// "Far from the target" for the stuck-encoder check: 1 mrad (0.057 deg), under the smallest
/// move of a scan (the thesis' 1 cm steps move a joint by 5-10 mrad; 10 mrad missed them) and
/// well over encoder noise and the drives' steady-state error.
constexpr double kStuckFarRad = 0.001;

modbus_t* Ctx(void* p) {
  return static_cast<modbus_t*>(p);
}

std::string Hex(std::uint32_t v, int digits) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%0*X", digits, v);
  return buf;
}

void SleepUs(long us) {
  timespec ts{us / 1000000, (us % 1000000) * 1000};
  nanosleep(&ts, nullptr);
}

}  // namespace

ModbusJointBus::ModbusJointBus(ModbusConfig config, std::vector<JointConfig> joints)
    : config_(std::move(config)), joints_(std::move(joints)) {
  servos_.resize(joints_.size());
  for (const JointConfig& j : joints_) names_.push_back(j.name);
  if (config_.rtu) {
    const ModbusRtuConfig& r = *config_.rtu;
    endpoint_ = "rtu " + r.device + " " + std::to_string(r.baud) + " " +
                std::to_string(r.data_bits) + r.parity + std::to_string(r.stop_bits);
  } else {
    endpoint_ = "tcp " + config_.tcp;
  }
}

ModbusJointBus::~ModbusJointBus() {
  Close();
}

std::string ModbusJointBus::Label(std::size_t j) const {
  return "joint " + joints_[j].name + " (Modbus unit " + std::to_string(joints_[j].unit_id) + ")";
}

void ModbusJointBus::SetTimeout(int ms) {
  modbus_set_response_timeout(Ctx(ctx_), ms / 1000, (ms % 1000) * 1000);
  modbus_set_byte_timeout(Ctx(ctx_), ms / 1000, (ms % 1000) * 1000);
}

Status ModbusJointBus::Connect() {
  if (!ctx_) {
    if (config_.rtu) {
      const ModbusRtuConfig& r = *config_.rtu;
      ctx_ = modbus_new_rtu(r.device.c_str(), r.baud, r.parity, r.data_bits, r.stop_bits);
    } else {
      std::string host;
      int port = 0;
      if (!config_.SplitTcp(&host, &port)) {
        return Status::Error("modbus.tcp '" + config_.tcp + "' is not host:port");
      }
      ctx_ = modbus_new_tcp(host.c_str(), port);
    }
    if (!ctx_) return Status::Error("Modbus " + endpoint_ + ": " + modbus_strerror(errno));
    SetTimeout(config_.timeout_ms);
    modbus_set_error_recovery(Ctx(ctx_), MODBUS_ERROR_RECOVERY_NONE);
  }
  if (connected_) return Status::Ok();
  if (modbus_connect(Ctx(ctx_)) != 0) {
    return Status::Error("Modbus " + endpoint_ + ": connect: " + modbus_strerror(errno));
  }
  connected_ = true;
  return Status::Ok();
}

template <typename F>
Status ModbusJointBus::Transact(std::size_t j, const char* what, F request) {
  const int unit = j < joints_.size() ? joints_[j].unit_id
                                      : (config_.estop_unit_id >= 0 ? config_.estop_unit_id
                                                                    : joints_.front().unit_id);
  const std::string who = j < joints_.size() ? Label(j) : "Modbus unit " + std::to_string(unit);
  for (const auto& [silent, why] : silent_units_) {
    if (silent == unit) return Status::Error(who + ": " + what + " not sent: " + why);
  }
  std::string last;
  for (int attempt = 0; attempt <= config_.retries; ++attempt) {
    if (Status s = Connect(); !s) {
      last = s.message();
      continue;
    }
    modbus_set_slave(Ctx(ctx_), unit);
    if (request(Ctx(ctx_)) >= 0) return Status::Ok();
    const int err = errno;
    last = modbus_strerror(err);
    if (err == ECONNRESET || err == EPIPE || err == ENOTCONN || err == EBADF || !config_.rtu) {
      // TCP: a fresh connection for the next try, so that a late answer to this request
      // cannot be taken for the next one (flushing misses answers still on their way; their
      // transaction id then fails the next request as "Invalid data").
      modbus_close(Ctx(ctx_));
      connected_ = false;
    } else {
      modbus_flush(Ctx(ctx_));  // RTU: drop what arrived; the bus has no connection to renew
    }
  }
  const std::string failure = std::string(what) + " failed after " +
                              std::to_string(config_.retries + 1) + " attempts (timeout " +
                              std::to_string(config_.timeout_ms) + " ms): " + last;
  silent_units_.emplace_back(
      unit, "unit " + std::to_string(unit) + " silent this cycle (" + failure + ")");
  return Status::Error(who + ": " + failure);
}

Status ModbusJointBus::ReadServo(std::size_t j) {
  int start = 0, count = 0;
  config_.registers.FeedbackSpan(&start, &count);
  std::vector<std::uint16_t> regs(count);
  Status s = Transact(j, "read registers", [&](modbus_t* c) {
    return modbus_read_registers(c, start, count, regs.data());
  });
  Servo& v = servos_[j];
  v.unreachable = !s;
  if (!s) return s;
  if (!modbus::DecodeFeedback(config_.registers, start, regs, &v.feedback)) {
    return Status::Error(Label(j) + ": feedback registers not covered by the read");
  }
  v.have_feedback = true;
  v.stamp_ns = MonotonicNowNs();
  return Status::Ok();
}

Status ModbusJointBus::WriteServo(std::size_t j, std::uint16_t control, std::int32_t target) {
  for (const modbus::RegisterWrite& w : modbus::EncodeCommand(config_.registers, control, target)) {
    Status s = Transact(j, "write registers", [&](modbus_t* c) {
      return modbus_write_registers(c, w.start, static_cast<int>(w.values.size()), w.values.data());
    });
    servos_[j].unreachable = !s;
    if (!s) return s;
  }
  servos_[j].control = control;
  servos_[j].target = target;
  return Status::Ok();
}

Status ModbusJointBus::ReadEstop(bool* pressed) {
  *pressed = false;
  if (config_.estop_discrete_input < 0) return Status::Ok();
  std::uint8_t bit = 0;
  Status s = Transact(joints_.size(), "read e-stop discrete input", [&](modbus_t* c) {
    return modbus_read_input_bits(c, config_.estop_discrete_input, 1, &bit);
  });
  *pressed = bit != 0;
  return s;
}

Status ModbusJointBus::Open() {
  silent_units_.clear();
  open_ = false;
  stopped_ = false;
  if (Status s = Connect(); !s) return s;
  // Start-up is outside the control cycle: the first answers may take longer (a servo booting,
  // a loaded host), so Open waits up to 10x the cycle timeout (at least 200 ms) per request.
  SetTimeout(std::max(10 * config_.timeout_ms, 200));
  Status result;
  for (std::size_t j = 0; j < servos_.size() && result; ++j) {
    servos_[j] = Servo{};
    result = ReadServo(j);
    servos_[j].target = servos_[j].feedback.position_counts;
  }
  SetTimeout(config_.timeout_ms);
  open_ = result.ok();
  return result;
}

void ModbusJointBus::StopAll(const std::string& reason) {
  if (!stopped_) {
    stopped_ = true;
    stop_reason_ = reason;
  }
  for (std::size_t j = 0; j < servos_.size(); ++j) {
    Servo& v = servos_[j];
    // Quick stop and hold; a servo that does not answer is already reported.
    if (!v.unreachable) {
      WriteServo(j, modbus::kControlEnable | modbus::kControlQuickStop, v.feedback.position_counts);
    }
  }
}

Status ModbusJointBus::Read(std::vector<JointState>* states) {
  if (!open_) return Status::Error("Modbus joints on " + endpoint_ + ": not open");
  silent_units_.clear();  // a new cycle: every unit is asked again
  if (stopped_) {
    // A servo whose exchanges failed may still hear the master (only its answers are lost or
    // garbled, and its own watchdog is fed by the requests): while the arm is stopped, tell it
    // every cycle to switch off, before its feedback read. A unit that does not answer costs
    // the same one timeout budget per cycle either way (its read is then not sent).
    for (std::size_t j = 0; j < servos_.size(); ++j) {
      if (servos_[j].unreachable) {
        (void)WriteServo(j, modbus::kControlQuickStop, servos_[j].feedback.position_counts);
      }
    }
  }
  bool new_fault = false;
  bool pressed = false;
  const Status estop_status = ReadEstop(&pressed);
  if (pressed && !estop_) new_fault = true;
  estop_ = estop_ || pressed;
  const std::int64_t now = MonotonicNowNs();
  states->assign(servos_.size(), JointState{});
  std::string errors;
  for (std::size_t j = 0; j < servos_.size(); ++j) {
    Servo& v = servos_[j];
    const JointConfig& jc = joints_[j];
    auto latch = [&](const std::string& why) {
      if (v.fault.empty()) {
        v.fault = why;
        new_fault = true;
      }
    };
    const Status s = ReadServo(j);
    if (!s) latch(s.message().substr(Label(j).size() + 2));
    if (estop_) {
      latch("e-stop (discrete input " + std::to_string(config_.estop_discrete_input) + ") pressed");
    }
    if (!estop_status && v.fault.empty()) latch(estop_status.message());
    const std::uint16_t sw = v.feedback.status_word;
    if (s && (sw & modbus::kStatusFault)) {
      latch("servo fault (status word " + Hex(sw, 4) + ", fault code " +
            Hex(v.feedback.fault_code, 4) + ")");
    }
    const bool enabled = sw & modbus::kStatusEnabled;
    const double far_counts = std::max(50.0, kStuckFarRad * std::abs(jc.CountsPerRad()));
    if (s && enabled && !(v.control & modbus::kControlQuickStop) &&
        std::abs(double(v.target) - v.feedback.position_counts) > far_counts) {
      if (v.feedback.position_counts != v.stuck_reference || v.stuck_since_ns == 0) {
        v.stuck_reference = v.feedback.position_counts;
        v.stuck_since_ns = now;
      } else if (now - v.stuck_since_ns > kStuckEncoderNs) {
        latch("encoder stuck at " + std::to_string(v.feedback.position_counts) +
              " counts while the target is " + std::to_string(v.target) + " counts");
      }
    } else {
      v.stuck_since_ns = 0;
    }
    JointState& st = (*states)[j];
    st.position_rad = jc.ToRad(v.feedback.position_counts);
    st.velocity_rad_s = double(v.feedback.velocity_counts_s) / jc.CountsPerRad();
    st.enabled = enabled && v.fault.empty();
    st.fault = !v.fault.empty();
    st.fault_text = v.fault;
    st.stamp_ns = v.stamp_ns;
    if (st.fault) errors += (errors.empty() ? "" : "; ") + Label(j) + ": " + v.fault;
  }
  if (new_fault) StopAll(errors);
  if (!errors.empty()) return Status::Error(errors);
  return Status::Ok();
}

Status ModbusJointBus::Write(const std::vector<double>& target) {
  if (!open_) return Status::Error("Modbus joints on " + endpoint_ + ": not open");
  if (target.size() != servos_.size()) {
    return Status::Error("Modbus joints: " + std::to_string(target.size()) + " targets for " +
                         std::to_string(servos_.size()) + " joints");
  }
  if (stopped_) {
    return Status::Error("Modbus joints stopped after a fault (" + stop_reason_ +
                         "): ResetFaults, then Enable");
  }
  for (std::size_t j = 0; j < servos_.size(); ++j) {
    const JointConfig& jc = joints_[j];
    if (!std::isfinite(target[j]) || target[j] < jc.min_rad - 1e-9 ||
        target[j] > jc.max_rad + 1e-9) {
      return Status::Error(Label(j) + ": target " + std::to_string(target[j]) + " rad outside [" +
                           std::to_string(jc.min_rad) + ", " + std::to_string(jc.max_rad) + "]");
    }
  }
  std::string errors;
  for (std::size_t j = 0; j < servos_.size(); ++j) {
    Status s = WriteServo(j, modbus::kControlEnable, joints_[j].ToCounts(target[j]));
    if (!s) {
      if (servos_[j].fault.empty()) servos_[j].fault = s.message().substr(Label(j).size() + 2);
      errors += (errors.empty() ? "" : "; ") + s.message();
    }
  }
  if (!errors.empty()) {
    StopAll(errors);
    return Status::Error(errors);
  }
  return Status::Ok();
}

Status ModbusJointBus::Enable() {
  silent_units_.clear();
  if (!open_) return Status::Error("Modbus joints on " + endpoint_ + ": not open");
  if (stopped_) {
    return Status::Error("Modbus joints stopped after a fault (" + stop_reason_ +
                         "): ResetFaults first");
  }
  for (std::size_t j = 0; j < servos_.size(); ++j) {
    if (Status s = ReadServo(j); !s) return s;
    if (servos_[j].feedback.status_word & modbus::kStatusFault) {
      return Status::Error(Label(j) + ": servo in fault (code " +
                           Hex(servos_[j].feedback.fault_code, 4) + "); ResetFaults first");
    }
    if (Status s = WriteServo(j, modbus::kControlEnable, servos_[j].feedback.position_counts); !s)
      return s;
  }
  const std::int64_t deadline = MonotonicNowNs() + 500'000'000;
  while (MonotonicNowNs() < deadline) {
    bool all = true;
    for (std::size_t j = 0; j < servos_.size(); ++j) {
      if (Status s = ReadServo(j); !s) return s;
      all = all && (servos_[j].feedback.status_word & modbus::kStatusEnabled);
    }
    if (all) return Status::Ok();
    SleepUs(2000);
  }
  return Status::Error("Modbus joints: servos did not report enabled within 500 ms");
}

Status ModbusJointBus::Disable() {
  if (!open_) return Status::Ok();
  Status result;
  for (std::size_t j = 0; j < servos_.size(); ++j) {
    Servo& v = servos_[j];
    // Hold, then servo off. Unreachable servos are skipped (already reported as faults).
    Status s = ReadServo(j);
    if (s)
      s = WriteServo(j, modbus::kControlEnable | modbus::kControlQuickStop,
                     v.feedback.position_counts);
    if (s) s = WriteServo(j, 0, v.feedback.position_counts);
    if (!s && result) result = s;
  }
  const std::int64_t deadline = MonotonicNowNs() + 300'000'000;
  while (result && MonotonicNowNs() < deadline) {
    bool any = false;
    for (std::size_t j = 0; j < servos_.size(); ++j) {
      if (Status s = ReadServo(j); !s) return s;
      any = any || (servos_[j].feedback.status_word & modbus::kStatusEnabled);
    }
    if (!any) return Status::Ok();
    SleepUs(2000);
  }
  return result ? Status::Error("Modbus joints: servos still enabled 300 ms after disable")
                : result;
}

Status ModbusJointBus::ResetFaults() {
  silent_units_.clear();
  if (!open_) return Status::Error("Modbus joints on " + endpoint_ + ": not open");
  stopped_ = false;
  stop_reason_.clear();
  estop_ = false;
  Status result;
  for (std::size_t j = 0; j < servos_.size(); ++j) {
    Servo& v = servos_[j];
    v.fault.clear();
    v.stuck_since_ns = 0;
    // Rising edge of the fault-reset bit, then idle (servo off).
    Status s = WriteServo(j, 0, v.feedback.position_counts);
    if (s) s = WriteServo(j, modbus::kControlFaultReset, v.feedback.position_counts);
    if (s) s = WriteServo(j, 0, v.feedback.position_counts);
    if (!s && result) result = s;
  }
  if (!result) return result;
  std::vector<JointState> states;
  return Read(&states);
}

void ModbusJointBus::Close() {
  if (ctx_) {
    if (connected_) modbus_close(Ctx(ctx_));
    modbus_free(Ctx(ctx_));
  }
  ctx_ = nullptr;
  connected_ = false;
  open_ = false;
}

}  // namespace armeye
