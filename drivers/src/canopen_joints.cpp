#include "armeye/drivers/canopen_joints.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "armeye/protocols/canopen.hpp"
#include "armeye/protocols/cia402.hpp"

namespace armeye {

using canopen::NmtState;

struct CanOpenJointBus::Node {
  std::uint8_t id = 0;
  std::uint16_t statusword = 0;
  std::int32_t position = 0;
  std::int32_t velocity = 0;
  bool have_feedback = false;
  bool tpdo1_this_cycle = false;
  bool tpdo2_this_cycle = false;
  int missed_cycles = 0;
  std::int64_t feedback_ns = 0;
  std::int64_t heartbeat_ns = 0;
  NmtState nmt = NmtState::kBootUp;
  bool heartbeat_seen = false;
  std::uint16_t controlword = cia402::kCmdDisableVoltage;
  std::int32_t target = 0;
  std::string fault;      ///< latched master-side fault
  std::string last_emcy;  ///< text of the last non-zero EMCY
  std::int32_t stuck_reference = 0;
  std::int64_t stuck_since_ns = 0;
  bool sdo_waiting = false;
  bool sdo_done = false;
  canopen::SdoResponse sdo;
};

namespace {

constexpr std::int64_t kStuckEncoderNs = 250'000'000;  // no count change while far from target
/// "Far from the target" for the stuck-encoder check: 1 mrad (0.057 deg), under the smallest
/// move of a scan (the thesis' 1 cm steps move a joint by 5-10 mrad; 10 mrad missed them) and
/// well over encoder noise and the drives' steady-state error.
constexpr double kStuckFarRad = 0.001;

std::string Hex(std::uint32_t v, int digits) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%0*X", digits, v);
  return buf;
}

}  // namespace

CanOpenJointBus::CanOpenJointBus(std::unique_ptr<CanBus> bus, CanConfig config,
                                 std::vector<JointConfig> joints)
    : bus_(std::move(bus)), config_(std::move(config)), joints_(std::move(joints)) {
  nodes_.resize(joints_.size());
  for (std::size_t j = 0; j < joints_.size(); ++j) {
    names_.push_back(joints_[j].name);
    nodes_[j].id = static_cast<std::uint8_t>(joints_[j].node_id);
  }
}

CanOpenJointBus::~CanOpenJointBus() {
  Close();
}

std::string CanOpenJointBus::Label(std::size_t j) const {
  return "joint " + joints_[j].name + " (CAN node " + std::to_string(nodes_[j].id) + ")";
}

void CanOpenJointBus::Dispatch(const can::Frame& f, std::int64_t stamp_ns) {
  if (f.error || f.extended || f.remote) return;
  const std::uint8_t id = canopen::NodeOf(f);
  auto it = std::find_if(nodes_.begin(), nodes_.end(), [&](const Node& n) { return n.id == id; });
  if (it == nodes_.end()) return;
  Node& n = *it;
  std::uint8_t node = 0;
  switch (canopen::FunctionOf(f)) {
    case canopen::kCobTpdo1: {
      canopen::DriveFeedback fb;
      if (canopen::DecodeTpdo1(f, &node, &fb, nullptr)) {
        n.statusword = fb.statusword;
        n.position = fb.position_counts;
        n.have_feedback = true;
        n.tpdo1_this_cycle = true;
        n.feedback_ns = stamp_ns;
      }
      break;
    }
    case canopen::kCobTpdo2: {
      std::int32_t v = 0;
      if (canopen::DecodeTpdo2(f, &node, &v, nullptr)) {
        n.velocity = v;
        n.tpdo2_this_cycle = true;
      }
      break;
    }
    case canopen::kCobEmcy: {
      canopen::Emcy e;
      if (canopen::DecodeEmcy(f, &node, &e, nullptr)) {
        if (e.error_code != 0) {
          n.last_emcy = "EMCY " + canopen::DescribeEmcyCode(e.error_code);
          if (n.fault.empty()) n.fault = n.last_emcy;
        }
      }
      break;
    }
    case canopen::kCobHeartbeat: {
      NmtState s;
      if (canopen::DecodeHeartbeat(f, &node, &s, nullptr)) {
        if (open_ && s == NmtState::kBootUp && n.fault.empty()) {
          n.fault = "drive rebooted (boot-up heartbeat)";
        }
        n.nmt = s;
        n.heartbeat_ns = stamp_ns;
        n.heartbeat_seen = true;
      }
      break;
    }
    case canopen::kCobSdoTx: {
      canopen::SdoResponse r;
      if (n.sdo_waiting && canopen::DecodeSdoResponse(f, &node, &r, nullptr)) {
        n.sdo = r;
        n.sdo_done = true;
      }
      break;
    }
    default:
      break;
  }
}

Status CanOpenJointBus::SdoExchange(std::size_t j, const can::Frame& request,
                                    const std::string& what, bool upload, std::uint32_t* value) {
  Node& n = nodes_[j];
  const std::uint16_t index = static_cast<std::uint16_t>(request.data[1] | (request.data[2] << 8));
  const std::uint8_t sub = request.data[3];
  n.sdo_waiting = true;
  n.sdo_done = false;
  Status result;
  if (Status s = bus_->Send(request); !s) {
    result = Status::Error(Label(j) + ": " + what + ": " + s.message());
  }
  const std::int64_t deadline = MonotonicNowNs() + std::int64_t(config_.sdo_timeout_ms) * 1000000;
  while (result && (!n.sdo_done || n.sdo.index != index || n.sdo.subindex != sub)) {
    const std::int64_t left_us = (deadline - MonotonicNowNs()) / 1000;
    if (left_us <= 0) {
      result = Status::Error(Label(j) + ": " + what + ": no SDO response within " +
                             std::to_string(config_.sdo_timeout_ms) + " ms");
      break;
    }
    can::Frame f;
    std::int64_t stamp = 0;
    bool got = false;
    if (Status s = bus_->Receive(&f, &stamp, &got, static_cast<int>(left_us)); !s) {
      result = Status::Error(Label(j) + ": " + what + ": " + s.message());
      break;
    }
    if (got) Dispatch(f, stamp);
  }
  n.sdo_waiting = false;
  if (!result) return result;
  using Kind = canopen::SdoResponse::Kind;
  if (n.sdo.kind == Kind::kAbort) {
    return Status::Error(Label(j) + ": " + what +
                         " aborted: " + canopen::DescribeSdoAbort(n.sdo.value));
  }
  if (n.sdo.kind != (upload ? Kind::kUpload : Kind::kDownload)) {
    return Status::Error(Label(j) + ": " + what + ": unexpected SDO response");
  }
  if (value) *value = n.sdo.value;
  return Status::Ok();
}

Status CanOpenJointBus::SdoWrite(std::size_t j, std::uint16_t index, std::uint8_t sub,
                                 std::uint32_t value, std::uint8_t size) {
  const std::string what =
      "SDO write " + Hex(index, 4) + ":" + Hex(sub, 2).substr(2) + " = " + std::to_string(value);
  return SdoExchange(j, canopen::EncodeSdoDownload(nodes_[j].id, index, sub, value, size), what,
                     false, nullptr);
}

Status CanOpenJointBus::SdoRead(std::size_t j, std::uint16_t index, std::uint8_t sub,
                                std::uint32_t* value) {
  const std::string what = "SDO read " + Hex(index, 4) + ":" + Hex(sub, 2).substr(2);
  return SdoExchange(j, canopen::EncodeSdoUpload(nodes_[j].id, index, sub), what, true, value);
}

Status CanOpenJointBus::Configure(std::size_t j) {
  const JointConfig& jc = joints_[j];
  using namespace canopen;
  const std::int32_t a = jc.ToCounts(jc.min_rad);
  const std::int32_t b = jc.ToCounts(jc.max_rad);
  const auto vel = static_cast<std::uint32_t>(std::ceil(jc.RateToCounts(jc.max_velocity_rad_s)));
  const auto acc =
      static_cast<std::uint32_t>(std::ceil(jc.RateToCounts(jc.max_acceleration_rad_s2)));
  struct Write {
    std::uint16_t index;
    std::uint8_t sub;
    std::uint32_t value;
    std::uint8_t size;
  };
  const Write writes[] = {
      {kObjProducerHeartbeatTime, 0, static_cast<std::uint32_t>(config_.heartbeat_period_ms), 2},
      {kObjModesOfOperation, 0, static_cast<std::uint8_t>(kModeCyclicSynchronousPosition), 1},
      {kObjSoftwarePositionLimit, 1, static_cast<std::uint32_t>(std::min(a, b)), 4},
      {kObjSoftwarePositionLimit, 2, static_cast<std::uint32_t>(std::max(a, b)), 4},
      {kObjMaxProfileVelocity, 0, vel, 4},
      {kObjMaxAcceleration, 0, acc, 4},
      // RPDO1: disable mapping, map, enable; synchronous (acts on the next SYNC).
      {kObjRpdo1Mapping, 0, 0, 1},
      {kObjRpdo1Mapping, 1, Rpdo1Mapping()[0].Encode(), 4},
      {kObjRpdo1Mapping, 2, Rpdo1Mapping()[1].Encode(), 4},
      {kObjRpdo1Mapping, 0, 2, 1},
      {kObjRpdo1Communication, 2, 1, 1},
      {kObjTpdo1Mapping, 0, 0, 1},
      {kObjTpdo1Mapping, 1, Tpdo1Mapping()[0].Encode(), 4},
      {kObjTpdo1Mapping, 2, Tpdo1Mapping()[1].Encode(), 4},
      {kObjTpdo1Mapping, 0, 2, 1},
      {kObjTpdo1Communication, 2, 1, 1},  // transmission type 1: every SYNC
      {kObjTpdo2Mapping, 0, 0, 1},
      {kObjTpdo2Mapping, 1, Tpdo2Mapping()[0].Encode(), 4},
      {kObjTpdo2Mapping, 0, 1, 1},
      {kObjTpdo2Communication, 2, 1, 1},
  };
  for (const Write& w : writes) {
    if (Status s = SdoWrite(j, w.index, w.sub, w.value, w.size); !s) return s;
  }
  std::uint32_t mode = 0;
  if (Status s = SdoRead(j, kObjModesOfOperationDisplay, 0, &mode); !s) return s;
  if (static_cast<std::int8_t>(mode) != kModeCyclicSynchronousPosition) {
    return Status::Error(Label(j) + ": mode of operation display 0x6061 is " +
                         std::to_string(static_cast<std::int8_t>(mode)) + ", expected 8 (CSP)");
  }
  return Status::Ok();
}

Status CanOpenJointBus::Open() {
  open_ = false;
  stopped_ = false;
  // Drop whatever is queued from before.
  for (int i = 0; i < 1000; ++i) {
    can::Frame f;
    std::int64_t stamp;
    bool got = false;
    if (Status s = bus_->Receive(&f, &stamp, &got, 0); !s) return s;
    if (!got) break;
  }
  for (std::size_t j = 0; j < nodes_.size(); ++j) {
    Node& n = nodes_[j];
    const std::uint8_t id = n.id;
    n = Node{};
    n.id = id;
    if (Status s = bus_->Send(canopen::EncodeNmt(canopen::NmtCommand::kEnterPreOperational, n.id));
        !s) {
      return Status::Error(Label(j) + ": NMT pre-operational: " + s.message());
    }
  }
  for (std::size_t j = 0; j < nodes_.size(); ++j) {
    if (Status s = Configure(j); !s) return s;
  }
  const std::int64_t start_ns = MonotonicNowNs();
  for (std::size_t j = 0; j < nodes_.size(); ++j) {
    nodes_[j].heartbeat_seen = false;
    if (Status s = bus_->Send(canopen::EncodeNmt(canopen::NmtCommand::kStart, nodes_[j].id)); !s) {
      return Status::Error(Label(j) + ": NMT start: " + s.message());
    }
  }
  // Wait for every drive to report operational in its heartbeat.
  const std::int64_t deadline =
      start_ns + (std::int64_t(config_.heartbeat_timeout_ms) * 2 + 200) * 1000000;
  for (;;) {
    bool all = true;
    for (const Node& n : nodes_) all = all && n.heartbeat_seen && n.nmt == NmtState::kOperational;
    if (all) break;
    const std::int64_t left_us = (deadline - MonotonicNowNs()) / 1000;
    if (left_us <= 0) {
      for (std::size_t j = 0; j < nodes_.size(); ++j) {
        const Node& n = nodes_[j];
        if (!n.heartbeat_seen || n.nmt != NmtState::kOperational) {
          return Status::Error(Label(j) + ": no operational heartbeat after NMT start (" +
                               (n.heartbeat_seen ? canopen::ToString(n.nmt) : "none") + ")");
        }
      }
    }
    can::Frame f;
    std::int64_t stamp = 0;
    bool got = false;
    if (Status s =
            bus_->Receive(&f, &stamp, &got, static_cast<int>(std::max<std::int64_t>(left_us, 0)));
        !s) {
      return s;
    }
    if (got) Dispatch(f, stamp);
  }
  open_ = true;
  opened_ns_ = MonotonicNowNs();
  // First feedback: a few SYNC cycles.
  std::vector<JointState> states;
  Status last;
  for (int i = 0; i < 20; ++i) {
    last = Cycle(&states);
    bool all = true;
    for (const Node& n : nodes_) all = all && n.have_feedback;
    if (all) break;
  }
  for (std::size_t j = 0; j < nodes_.size(); ++j) {
    if (!nodes_[j].have_feedback) {
      open_ = false;
      return Status::Error(Label(j) + ": no TPDO after 20 SYNC cycles");
    }
    nodes_[j].target = nodes_[j].position;
  }
  // A drive that is already in fault (statusword, EMCY) opens: its fault stays latched, Read
  // reports it and Enable refuses until ResetFaults. Anything else wrong is an error of Open.
  return stopped_ ? Status::Ok() : last;
}

void CanOpenJointBus::StopAll(const std::string& reason) {
  if (!stopped_) {
    stopped_ = true;
    stop_reason_ = reason;
  }
  for (Node& n : nodes_) {
    n.controlword = cia402::kCmdQuickStop;
    n.target = n.position;
  }
  SendCommands();
}

Status CanOpenJointBus::SendCommands() {
  Status result;
  for (std::size_t j = 0; j < nodes_.size(); ++j) {
    const Node& n = nodes_[j];
    Status s = bus_->Send(canopen::EncodeRpdo1(n.id, {n.controlword, n.target}));
    if (!s && result) result = Status::Error(Label(j) + ": RPDO1: " + s.message());
  }
  return result;
}

Status CanOpenJointBus::Cycle(std::vector<JointState>* states) {
  if (!open_) return Status::Error("CAN joints on " + bus_->name() + ": not open");
  const std::int64_t start = MonotonicNowNs();
  for (Node& n : nodes_) n.tpdo1_this_cycle = n.tpdo2_this_cycle = false;
  Status send = bus_->Send(canopen::EncodeSync());
  last_sync_ns_ = start;
  const std::int64_t wait_us = std::min<std::int64_t>(config_.sync_period_us / 2, 2000);
  const std::int64_t deadline = start + wait_us * 1000;
  for (;;) {
    bool all = true;
    for (const Node& n : nodes_) all = all && n.tpdo1_this_cycle && n.tpdo2_this_cycle;
    const std::int64_t left_us =
        all ? 0 : std::max<std::int64_t>((deadline - MonotonicNowNs()) / 1000, 0);
    can::Frame f;
    std::int64_t stamp = 0;
    bool got = false;
    Status s = bus_->Receive(&f, &stamp, &got, static_cast<int>(left_us));
    if (!s) {
      send = s;
      break;
    }
    if (!got) {
      if (all || left_us == 0) break;
      continue;
    }
    Dispatch(f, stamp);
  }
  const std::int64_t now = MonotonicNowNs();
  const CanHealth health = bus_->health();
  states->assign(nodes_.size(), JointState{});
  std::string errors;
  bool new_fault = false;
  for (std::size_t j = 0; j < nodes_.size(); ++j) {
    Node& n = nodes_[j];
    const JointConfig& jc = joints_[j];
    auto latch = [&](const std::string& why) {
      if (n.fault.empty()) {
        n.fault = why;
        new_fault = true;
      }
    };
    if (!n.fault.empty() && !stopped_) new_fault = true;  // latched by Dispatch (EMCY, reboot)
    n.missed_cycles = n.tpdo1_this_cycle ? 0 : n.missed_cycles + 1;
    if (n.missed_cycles >= config_.pdo_timeout_cycles) {
      latch("no TPDO for " + std::to_string(n.missed_cycles) +
            " SYNC cycles (frames dropped or drive silent)");
    }
    const std::int64_t since_hb = now - std::max(n.heartbeat_ns, opened_ns_);
    if (since_hb > std::int64_t(config_.heartbeat_timeout_ms) * 1000000) {
      latch("heartbeat lost (none for " + std::to_string(since_hb / 1000000) + " ms, timeout " +
            std::to_string(config_.heartbeat_timeout_ms) + " ms)");
    } else if (n.heartbeat_seen && n.nmt != NmtState::kOperational) {
      latch(std::string("NMT state ") + canopen::ToString(n.nmt) + " instead of operational");
    }
    if (health.bus_off) latch("CAN bus-off on " + bus_->name() + ": " + health.last_error);
    const cia402::State st = cia402::DecodeStatusword(n.statusword);
    const bool drive_fault =
        st == cia402::State::kFault || st == cia402::State::kFaultReactionActive;
    if (drive_fault) {
      latch("drive fault (statusword " + Hex(n.statusword, 4) + ")" +
            (n.last_emcy.empty() ? "" : ", " + n.last_emcy));
    }
    // Encoder stuck: enabled, far from the target, and not a single count of change. A cycle
    // without a fresh TPDO brings no new position: it neither resets nor advances the check
    // (a late TPDO under load must not hide a stuck encoder; a missing one is reported above).
    const double far_counts = std::max(50.0, kStuckFarRad * std::abs(jc.CountsPerRad()));
    if (st == cia402::State::kOperationEnabled &&
        std::abs(double(n.target) - n.position) > far_counts) {
      if (!n.tpdo1_this_cycle) {
        // no new sample this cycle
      } else if (n.position != n.stuck_reference || n.stuck_since_ns == 0) {
        n.stuck_reference = n.position;
        n.stuck_since_ns = now;
      } else if (now - n.stuck_since_ns > kStuckEncoderNs) {
        latch("encoder stuck at " + std::to_string(n.position) + " counts while the target is " +
              std::to_string(n.target) + " counts");
      }
    } else {
      n.stuck_since_ns = 0;
    }
    JointState& s = (*states)[j];
    s.position_rad = jc.ToRad(n.position);
    s.velocity_rad_s = double(n.velocity) / jc.CountsPerRad();
    s.enabled = st == cia402::State::kOperationEnabled && n.fault.empty();
    s.fault = !n.fault.empty() || drive_fault;
    s.fault_text = n.fault;
    s.stamp_ns = n.feedback_ns;
    if (s.fault) errors += (errors.empty() ? "" : "; ") + Label(j) + ": " + n.fault;
  }
  if (new_fault) StopAll(errors);
  if (!errors.empty()) return Status::Error(errors);
  if (!send) return Status::Error("CAN joints on " + bus_->name() + ": " + send.message());
  return Status::Ok();
}

Status CanOpenJointBus::Read(std::vector<JointState>* states) {
  return Cycle(states);
}

Status CanOpenJointBus::Write(const std::vector<double>& target) {
  if (!open_) return Status::Error("CAN joints on " + bus_->name() + ": not open");
  if (target.size() != nodes_.size()) {
    return Status::Error("CAN joints: " + std::to_string(target.size()) + " targets for " +
                         std::to_string(nodes_.size()) + " joints");
  }
  if (stopped_) {
    SendCommands();  // keep the quick stop asserted
    return Status::Error("CAN joints stopped after a fault (" + stop_reason_ +
                         "): ResetFaults, then Enable");
  }
  for (std::size_t j = 0; j < nodes_.size(); ++j) {
    const JointConfig& jc = joints_[j];
    if (!std::isfinite(target[j]) || target[j] < jc.min_rad - 1e-9 ||
        target[j] > jc.max_rad + 1e-9) {
      return Status::Error(Label(j) + ": target " + std::to_string(target[j]) + " rad outside [" +
                           std::to_string(jc.min_rad) + ", " + std::to_string(jc.max_rad) + "]");
    }
  }
  for (std::size_t j = 0; j < nodes_.size(); ++j) nodes_[j].target = joints_[j].ToCounts(target[j]);
  return SendCommands();
}

Status CanOpenJointBus::WaitForStates(int timeout_ms, bool want_enabled,
                                      std::vector<JointState>* states) {
  const std::int64_t deadline = MonotonicNowNs() + std::int64_t(timeout_ms) * 1000000;
  Status s;
  while (MonotonicNowNs() < deadline) {
    s = Cycle(states);
    if (!s) return s;
    bool done = true;
    for (std::size_t j = 0; j < nodes_.size(); ++j) {
      bool enabled = false;
      const cia402::State st = cia402::DecodeStatusword(nodes_[j].statusword);
      const std::uint16_t next =
          cia402::NextControlwordToEnable(st, nodes_[j].controlword, &enabled);
      if (want_enabled) {
        if (st == cia402::State::kFault) {
          return Status::Error(Label(j) + ": drive in fault; ResetFaults first");
        }
        if (!enabled) {
          nodes_[j].controlword = next;
          nodes_[j].target = nodes_[j].position;
        }
        done = done && enabled;
      } else {
        done =
            done && st != cia402::State::kOperationEnabled && st != cia402::State::kQuickStopActive;
      }
    }
    if (done) return Status::Ok();
    if (Status w = SendCommands(); !w) return w;
    timespec ts{0, config_.sync_period_us * 1000L / 2};
    nanosleep(&ts, nullptr);
  }
  std::string which;
  for (std::size_t j = 0; j < nodes_.size(); ++j) {
    which += (which.empty() ? "" : ", ") + joints_[j].name + " " +
             cia402::ToString(cia402::DecodeStatusword(nodes_[j].statusword));
  }
  return Status::Error("CAN joints: drives did not reach " +
                       std::string(want_enabled ? "operation enabled" : "a disabled state") +
                       " within " + std::to_string(timeout_ms) + " ms (" + which + ")");
}

Status CanOpenJointBus::Enable() {
  if (!open_) return Status::Error("CAN joints on " + bus_->name() + ": not open");
  if (stopped_) {
    return Status::Error("CAN joints stopped after a fault (" + stop_reason_ +
                         "): ResetFaults first");
  }
  for (Node& n : nodes_) n.target = n.position;
  std::vector<JointState> states;
  Status s = WaitForStates(1000, true, &states);
  for (Node& n : nodes_) n.controlword = cia402::kCmdEnableOperation;
  return s;
}

Status CanOpenJointBus::Disable() {
  if (!open_) return Status::Ok();
  // Hold where the joints are, then switch the power stage off (shutdown -> ready to switch on).
  for (Node& n : nodes_) n.target = n.position;
  std::vector<JointState> states;
  if (!stopped_) {
    SendCommands();
    Cycle(&states);
  }
  for (Node& n : nodes_) n.controlword = cia402::kCmdShutdown;
  SendCommands();
  const std::int64_t deadline = MonotonicNowNs() + 500'000'000;
  Status s;
  while (MonotonicNowNs() < deadline) {
    s = Cycle(&states);
    bool done = true;
    for (const Node& n : nodes_) {
      const cia402::State st = cia402::DecodeStatusword(n.statusword);
      done =
          done && st != cia402::State::kOperationEnabled && st != cia402::State::kQuickStopActive;
    }
    if (done) return Status::Ok();
    SendCommands();
    timespec ts{0, config_.sync_period_us * 1000L / 2};
    nanosleep(&ts, nullptr);
  }
  return Status::Error("CAN joints: drives did not confirm the disable within 500 ms" +
                       (s ? std::string() : " (" + s.message() + ")"));
}

Status CanOpenJointBus::ResetFaults() {
  if (!open_) return Status::Error("CAN joints on " + bus_->name() + ": not open");
  for (Node& n : nodes_) {
    n.fault.clear();
    n.last_emcy.clear();
    n.missed_cycles = 0;
    n.stuck_since_ns = 0;
    n.controlword = cia402::kCmdDisableVoltage;
    n.target = n.position;
  }
  stopped_ = false;
  stop_reason_.clear();
  SendCommands();
  std::vector<JointState> states;
  const std::int64_t deadline = MonotonicNowNs() + 500'000'000;
  Status s;
  while (MonotonicNowNs() < deadline) {
    s = Cycle(&states);
    bool any_fault = false;
    for (Node& n : nodes_) {
      if (cia402::DecodeStatusword(n.statusword) == cia402::State::kFault) {
        any_fault = true;
        // Rising edge of bit 7: 0x0000 one cycle, then 0x0080.
        n.controlword = n.controlword == cia402::kCmdFaultReset ? cia402::kCmdDisableVoltage
                                                                : cia402::kCmdFaultReset;
      } else {
        n.controlword = cia402::kCmdDisableVoltage;
      }
    }
    if (!any_fault && s) break;
    if (!any_fault && !s) return s;  // a master-side fault is still present (e.g. no heartbeat)
    SendCommands();
    for (Node& n : nodes_) n.fault.clear();
    stopped_ = false;
    timespec ts{0, config_.sync_period_us * 1000L / 2};
    nanosleep(&ts, nullptr);
  }
  return s;
}

void CanOpenJointBus::Close() {
  if (!open_) return;
  for (std::size_t j = 0; j < nodes_.size(); ++j) {
    bus_->Send(canopen::EncodeNmt(canopen::NmtCommand::kEnterPreOperational, nodes_[j].id));
  }
  open_ = false;
}

}  // namespace armeye
