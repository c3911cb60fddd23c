#include "sim_drives_models.hpp"

#include <algorithm>
#include <cmath>

namespace armeye::sim {

using namespace canopen;

void Axis::Step(double dt, bool torque_on) {
  if (!torque_on) {
    velocity = 0.0;
    target = position;
    return;
  }
  const double err = target - position;
  const double v_stop = std::copysign(std::sqrt(2.0 * max_acceleration * std::abs(err)), err);
  const double v_des = std::clamp(v_stop, -max_velocity, max_velocity);
  const double dv = std::clamp(v_des - velocity, -max_acceleration * dt, max_acceleration * dt);
  velocity += dv;
  position += velocity * dt;
  if (std::abs(target - position) < 0.5 && std::abs(velocity) <= max_acceleration * dt + 1e-9) {
    position = target;
    velocity = 0.0;
  }
}

bool Axis::SetTarget(double counts) {
  target = std::clamp(counts, min_position, max_position);
  return target != counts;
}

std::int32_t Encoder::Read(double position, std::mt19937_64& rng) {
  if (stuck) return stuck_value;
  double p = position;
  if (noise_counts > 0) p += std::normal_distribution<double>(0.0, noise_counts)(rng);
  return static_cast<std::int32_t>(std::llround(p));
}

// ---- CANopen drive ----------------------------------------------------------------------------

CanopenDrive::CanopenDrive(const JointConfig& j, double noise_counts)
    : joint_name_(j.name), node_(static_cast<std::uint8_t>(j.node_id)) {
  encoder_.noise_counts = noise_counts;
  axis_.position = double(j.zero_offset_counts);  // powered up at the joint's zero
  axis_.target = axis_.position;
  axis_.max_velocity = j.RateToCounts(j.max_velocity_rad_s);
  axis_.max_acceleration = j.RateToCounts(j.max_acceleration_rad_s2);
  const std::uint32_t vel = static_cast<std::uint32_t>(std::ceil(axis_.max_velocity));
  const std::uint32_t acc = static_cast<std::uint32_t>(std::ceil(axis_.max_acceleration));
  auto add = [&](std::uint16_t index, std::uint8_t sub, std::uint32_t value, std::uint8_t size,
                 bool writable, bool mappable = false) {
    od_[Key(index, sub)] = Entry{value, size, writable, mappable};
  };
  add(0x1000, 0, 0x00020192, 4, false);  // device type: CiA 402 servo drive
  add(kObjErrorRegister, 0, 0, 1, false);
  add(kObjProducerHeartbeatTime, 0, 0, 2, true);
  add(kObjRpdo1Communication, 1, kCobRpdo1 + node_, 4, false);
  add(kObjRpdo1Communication, 2, 255, 1, true);
  add(kObjRpdo1Mapping, 0, 0, 1, true);
  add(kObjRpdo1Mapping, 1, 0, 4, true);
  add(kObjRpdo1Mapping, 2, 0, 4, true);
  add(kObjTpdo1Communication, 1, kCobTpdo1 + node_, 4, false);
  add(kObjTpdo1Communication, 2, 255, 1, true);
  add(kObjTpdo2Communication, 1, kCobTpdo2 + node_, 4, false);
  add(kObjTpdo2Communication, 2, 255, 1, true);
  add(kObjTpdo1Mapping, 0, 0, 1, true);
  add(kObjTpdo1Mapping, 1, 0, 4, true);
  add(kObjTpdo1Mapping, 2, 0, 4, true);
  add(kObjTpdo2Mapping, 0, 0, 1, true);
  add(kObjTpdo2Mapping, 1, 0, 4, true);
  add(kObjTpdo2Mapping, 2, 0, 4, true);
  add(kObjErrorCode, 0, 0, 2, false, true);
  add(kObjControlword, 0, 0, 2, true, true);
  add(kObjStatusword, 0, 0, 2, false, true);
  add(kObjModesOfOperation, 0, 0, 1, true, true);
  add(kObjModesOfOperationDisplay, 0, 0, 1, false, true);
  add(kObjPositionActual, 0, 0, 4, false, true);
  add(kObjVelocityActual, 0, 0, 4, false, true);
  add(kObjTargetPosition, 0, 0, 4, true, true);
  add(kObjSoftwarePositionLimit, 1, 0x80000000u, 4, true);
  add(kObjSoftwarePositionLimit, 2, 0x7FFFFFFFu, 4, true);
  add(kObjMaxProfileVelocity, 0, vel, 4, true);
  add(kObjMaxAcceleration, 0, acc, 4, true);
}

CanopenDrive::Entry* CanopenDrive::Find(std::uint16_t index, std::uint8_t sub) {
  auto it = od_.find(Key(index, sub));
  return it == od_.end() ? nullptr : &it->second;
}

std::uint32_t CanopenDrive::Get(std::uint16_t index, std::uint8_t sub) {
  const Entry* e = Find(index, sub);
  return e ? e->value : 0;
}

void CanopenDrive::Set(std::uint16_t index, std::uint8_t sub, std::uint32_t value) {
  if (Entry* e = Find(index, sub)) e->value = value;
}

std::vector<PdoMapEntry> CanopenDrive::Mapping(std::uint16_t mapping_index) {
  std::vector<PdoMapEntry> m;
  const std::uint32_t n = Get(mapping_index, 0);
  for (std::uint32_t i = 1; i <= n; ++i) {
    m.push_back(PdoMapEntry::Decode(Get(mapping_index, static_cast<std::uint8_t>(i))));
  }
  return m;
}

std::uint32_t CanopenDrive::SdoWrite(std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                                     std::uint8_t size) {
  Entry* e = Find(index, sub);
  if (!e) {
    bool index_exists = false;
    for (const auto& [k, v] : od_) index_exists = index_exists || (k >> 8) == index;
    return index_exists ? kSdoAbortNoSubIndex : kSdoAbortNoObject;
  }
  if (!e->writable) return kSdoAbortReadOnly;
  if (size != 0 && size != e->size) return kSdoAbortTypeLength;
  const bool is_mapping =
      (index >= 0x1600 && index <= 0x17FF) || (index >= 0x1A00 && index <= 0x1BFF);
  const bool is_comm = (index >= 0x1400 && index <= 0x15FF) || (index >= 0x1800 && index <= 0x19FF);
  if ((is_mapping || is_comm) && nmt_ == NmtState::kOperational) return kSdoAbortDeviceState;
  if (is_mapping && sub > 0) {
    if (Get(index, 0) != 0) return kSdoAbortDeviceState;  // mapping must be disabled first
    const PdoMapEntry m = PdoMapEntry::Decode(value);
    const Entry* target = Find(m.index, m.subindex);
    if (!target) return kSdoAbortNoObject;
    if (!target->mappable || m.bits != target->size * 8) return kSdoAbortNotMappable;
  }
  if (is_mapping && sub == 0) {
    if (value > 2) return kSdoAbortValueTooHigh;
    std::vector<PdoMapEntry> m;
    for (std::uint32_t i = 1; i <= value; ++i) {
      m.push_back(PdoMapEntry::Decode(Get(index, static_cast<std::uint8_t>(i))));
    }
    std::size_t bytes = 0;
    if (!PdoMappingBytes(m, &bytes)) return kSdoAbortPdoLength;
  }
  if (index == kObjModesOfOperation &&
      static_cast<std::int8_t>(value) != kModeCyclicSynchronousPosition) {
    return kSdoAbortValueRange;  // this drive only implements cyclic synchronous position
  }
  if (index == kObjProducerHeartbeatTime && value > 0xFFFF) return kSdoAbortValueTooHigh;
  if (index == kObjMaxProfileVelocity || index == kObjMaxAcceleration) {
    if (value == 0) return kSdoAbortValueTooLow;
  }
  e->value = e->size == 4 ? value : value & ((1u << (8 * e->size)) - 1u);
  if (index == kObjModesOfOperation) Set(kObjModesOfOperationDisplay, 0, e->value);
  if (index == kObjMaxProfileVelocity) axis_.max_velocity = double(value);
  if (index == kObjMaxAcceleration) axis_.max_acceleration = double(value);
  if (index == kObjSoftwarePositionLimit) {
    axis_.min_position = double(static_cast<std::int32_t>(Get(index, 1)));
    axis_.max_position = double(static_cast<std::int32_t>(Get(index, 2)));
  }
  return 0;
}

bool CanopenDrive::Drop(std::mt19937_64& rng) {
  return faults.drop_rate > 0 &&
         std::uniform_real_distribution<double>(0, 1)(rng) < faults.drop_rate;
}

void CanopenDrive::Boot(double now_s, std::vector<can::Frame>* out) {
  out->push_back(EncodeHeartbeat(node_, NmtState::kBootUp));
  nmt_ = NmtState::kPreOperational;
  last_heartbeat_s_ = now_s;
}

void CanopenDrive::RaiseFault(std::uint16_t code, std::vector<can::Frame>* out) {
  sm_.RaiseFault();
  Set(kObjErrorCode, 0, code);
  Set(kObjErrorRegister, 0, 0x01);
  Emcy e;
  e.error_code = code;
  e.error_register = 0x01;
  out->push_back(EncodeEmcy(node_, e));
}

void CanopenDrive::OnFrame(const can::Frame& f, double now_s, std::mt19937_64& rng,
                           std::vector<can::Frame>* out) {
  if (f.error || f.extended || f.remote) return;
  std::uint8_t node = 0;
  if (f.id == kCobNmt) {
    NmtCommand c;
    if (!DecodeNmt(f, &c, &node, nullptr) || (node != 0 && node != node_)) return;
    switch (c) {
      case NmtCommand::kStart:
        nmt_ = NmtState::kOperational;
        break;
      case NmtCommand::kStop:
        nmt_ = NmtState::kStopped;
        break;
      case NmtCommand::kEnterPreOperational:
        nmt_ = NmtState::kPreOperational;
        break;
      case NmtCommand::kResetNode:
      case NmtCommand::kResetCommunication:
        sm_ = cia402::DriveStateMachine{};
        Boot(now_s, out);
        break;
    }
    return;
  }
  if (IsSync(f)) {
    last_sync_s_ = now_s;
    if (nmt_ == NmtState::kOperational) OnSync(rng, out);
    return;
  }
  if (NodeOf(f) != node_) return;
  const std::uint32_t fn = FunctionOf(f);
  if (fn == kCobSdoRx && nmt_ != NmtState::kStopped) {
    SdoRequest r;
    std::uint32_t abort = 0;
    if (!DecodeSdoRequest(f, &node, &r, &abort, nullptr)) {
      if (abort)
        out->push_back(EncodeSdoAbort(node_, std::uint16_t(f.data[1] | (f.data[2] << 8)), f.data[3],
                                      abort, true));
      return;
    }
    if (r.kind == SdoRequest::Kind::kAbort) return;
    if (r.kind == SdoRequest::Kind::kUpload) {
      const Entry* e = Find(r.index, r.subindex);
      if (!e) {
        out->push_back(EncodeSdoAbort(node_, r.index, r.subindex, kSdoAbortNoObject, true));
      } else {
        out->push_back(EncodeSdoUploadResponse(node_, r.index, r.subindex, e->value, e->size));
      }
      return;
    }
    const std::uint32_t abort_code = SdoWrite(r.index, r.subindex, r.value, r.size);
    if (abort_code) {
      out->push_back(EncodeSdoAbort(node_, r.index, r.subindex, abort_code, true));
    } else {
      out->push_back(EncodeSdoDownloadResponse(node_, r.index, r.subindex));
      if (r.index == kObjControlword) sm_.OnControlword(static_cast<std::uint16_t>(r.value));
    }
    return;
  }
  if (fn == kCobRpdo1 && nmt_ == NmtState::kOperational) {
    if (Drop(rng)) return;
    std::vector<std::uint32_t> values;
    const std::vector<PdoMapEntry> mapping = Mapping(kObjRpdo1Mapping);
    if (mapping.empty() || !UnpackPdo(f, mapping, &values)) {
      out->push_back(EncodeEmcy(node_, {0x8210, 0x10, {}}));  // PDO length error
      return;
    }
    pending_rpdo_ = values;
    if (Get(kObjRpdo1Communication, 2) >= 254) {  // event-driven: act at once
      for (std::size_t i = 0; i < mapping.size(); ++i) {
        Set(mapping[i].index, mapping[i].subindex, values[i]);
      }
      sm_.OnControlword(static_cast<std::uint16_t>(Get(kObjControlword, 0)));
      pending_rpdo_.reset();
    }
  }
}

void CanopenDrive::OnSync(std::mt19937_64& rng, std::vector<can::Frame>* out) {
  ++sync_count_;
  if (pending_rpdo_) {
    const std::vector<PdoMapEntry> mapping = Mapping(kObjRpdo1Mapping);
    for (std::size_t i = 0; i < mapping.size() && i < pending_rpdo_->size(); ++i) {
      Set(mapping[i].index, mapping[i].subindex, (*pending_rpdo_)[i]);
    }
    pending_rpdo_.reset();
    const cia402::State before = sm_.state();
    sm_.OnControlword(static_cast<std::uint16_t>(Get(kObjControlword, 0)));
    if (before == cia402::State::kFault && sm_.state() != cia402::State::kFault) {
      Set(kObjErrorCode, 0, 0);
      Set(kObjErrorRegister, 0, 0);
      out->push_back(EncodeEmcy(node_, {}));  // error reset
    }
    if (sm_.state() == cia402::State::kOperationEnabled) {
      axis_.SetTarget(double(static_cast<std::int32_t>(Get(kObjTargetPosition, 0))));
    }
  }
  if (sm_.state() == cia402::State::kQuickStopActive) axis_.target = axis_.position;
  // Sample and transmit (transmission type n: every n-th SYNC).
  const std::int32_t pos = encoder_.Read(axis_.position, rng);
  Set(kObjPositionActual, 0, static_cast<std::uint32_t>(pos));
  const double vel = encoder_.stuck ? 0.0 : axis_.velocity;
  Set(kObjVelocityActual, 0,
      static_cast<std::uint32_t>(static_cast<std::int32_t>(std::lround(vel))));
  const bool reached = std::abs(axis_.target - axis_.position) < 1.0 && axis_.Stopped();
  std::uint16_t extra = 0;
  if (sm_.state() == cia402::State::kOperationEnabled) extra |= cia402::kSwCspFollowing;
  if (reached) extra |= cia402::kSwTargetReached;
  Set(kObjStatusword, 0, sm_.Statusword(extra));
  struct Tx {
    std::uint16_t comm, mapping;
    std::uint32_t cob;
  };
  for (const Tx& t : {Tx{kObjTpdo1Communication, kObjTpdo1Mapping, kCobTpdo1},
                      Tx{kObjTpdo2Communication, kObjTpdo2Mapping, kCobTpdo2}}) {
    const std::uint32_t type = Get(t.comm, 2);
    if (type < 1 || type > 240 || sync_count_ % type != 0) continue;
    const std::vector<PdoMapEntry> mapping = Mapping(t.mapping);
    if (mapping.empty()) continue;
    std::vector<std::uint32_t> values;
    for (const PdoMapEntry& m : mapping) values.push_back(Get(m.index, m.subindex));
    if (Drop(rng)) continue;
    out->push_back(PackPdo(t.cob + node_, mapping, values));
  }
}

void CanopenDrive::Step(double now_s, double dt_s, std::mt19937_64& rng,
                        std::vector<can::Frame>* out) {
  (void)rng;
  if (faults.pending_fault_code) {
    RaiseFault(*faults.pending_fault_code, out);
    faults.pending_fault_code.reset();
  }
  if (faults.stuck_encoder && !encoder_.stuck) {
    encoder_.stuck = true;
    encoder_.stuck_value = static_cast<std::int32_t>(std::llround(axis_.position));
  } else if (!faults.stuck_encoder) {
    encoder_.stuck = false;
  }
  // Communication watchdog: enabled and no SYNC for kSyncTimeoutS (the master gone, the bus
  // off), the drive holds where it is and faults (EMCY 0x8130, lost if the bus is off).
  const bool enabled = sm_.state() == cia402::State::kOperationEnabled;
  if (enabled && !was_enabled_) last_sync_s_ = std::max(last_sync_s_, now_s);
  was_enabled_ = enabled;
  if (enabled && now_s - last_sync_s_ > kSyncTimeoutS) {
    axis_.target = axis_.position;
    RaiseFault(kSyncLossFaultCode, out);
  }
  axis_.Step(dt_s, sm_.TorqueOn());
  sm_.Step(axis_.Stopped());
  const std::uint32_t hb_ms = Get(kObjProducerHeartbeatTime, 0);
  if (hb_ms > 0 && !faults.silent_heartbeat && now_s - last_heartbeat_s_ >= hb_ms * 1e-3) {
    out->push_back(EncodeHeartbeat(node_, nmt_));
    last_heartbeat_s_ = now_s;
  }
}

// ---- Modbus servo -----------------------------------------------------------------------------

ModbusServo::ModbusServo(const JointConfig& j, const modbus::RegisterMap& map, double noise_counts)
    : joint_name_(j.name), unit_(j.unit_id), map_(map) {
  encoder_.noise_counts = noise_counts;
  axis_.position = double(j.zero_offset_counts);
  axis_.target = axis_.position;
  axis_.max_velocity = j.RateToCounts(j.max_velocity_rad_s);
  axis_.max_acceleration = j.RateToCounts(j.max_acceleration_rad_s2);
  const double a = j.ToCounts(j.min_rad), b = j.ToCounts(j.max_rad);
  axis_.min_position = std::min(a, b);
  axis_.max_position = std::max(a, b);
}

void ModbusServo::PublishFeedback(std::uint16_t* table, std::size_t size, std::mt19937_64& rng) {
  modbus::ServoFeedback fb;
  fb.position_counts = encoder_.Read(axis_.position, rng);
  fb.velocity_counts_s =
      encoder_.stuck ? 0 : static_cast<std::int32_t>(std::lround(axis_.velocity));
  fb.fault_code = fault_code_;
  std::uint16_t sw = 0;
  if (fault_code_ == 0) sw |= modbus::kStatusReady;
  if (enabled_) sw |= modbus::kStatusEnabled;
  if (fault_code_ != 0) sw |= modbus::kStatusFault;
  if (std::abs(axis_.target - axis_.position) < 1.0 && axis_.Stopped())
    sw |= modbus::kStatusTargetReached;
  if (!axis_.Stopped()) sw |= modbus::kStatusMoving;
  fb.status_word = sw;
  int start = 0, count = 0;
  map_.FeedbackSpan(&start, &count);
  if (start + count > static_cast<int>(size)) return;
  std::vector<std::uint16_t> regs(table + start, table + start + count);
  modbus::EncodeFeedback(map_, fb, start, &regs);
  std::copy(regs.begin(), regs.end(), table + start);
}

void ModbusServo::ApplyCommand(const std::uint16_t* table, std::size_t size) {
  if (map_.target + 2 > static_cast<int>(size) || map_.control_word >= static_cast<int>(size))
    return;
  const std::uint16_t cw = table[map_.control_word];
  const bool reset_edge =
      (cw & modbus::kControlFaultReset) && !(control_ & modbus::kControlFaultReset);
  control_ = cw;
  if (reset_edge) fault_code_ = 0;
  const bool want = (cw & modbus::kControlEnable) && fault_code_ == 0;
  if (want && !enabled_) axis_.target = axis_.position;  // enable holds where it is
  enabled_ = want;
  quick_stop_ = cw & modbus::kControlQuickStop;
  if (enabled_ && !quick_stop_) {
    axis_.SetTarget(double(modbus::DecodeI32(&table[map_.target], map_.word_order)));
  }
}

void ModbusServo::Step(double dt_s, bool estop) {
  if (faults.pending_fault_code) {
    fault_code_ = *faults.pending_fault_code;
    faults.pending_fault_code.reset();
  }
  if (faults.stuck_encoder && !encoder_.stuck) {
    encoder_.stuck = true;
    encoder_.stuck_value = static_cast<std::int32_t>(std::llround(axis_.position));
  } else if (!faults.stuck_encoder) {
    encoder_.stuck = false;
  }
  since_traffic_s_ += dt_s;
  if (enabled_ && since_traffic_s_ > kCommTimeoutS && fault_code_ == 0) {
    fault_code_ = kCommLossFaultCode;
    axis_.target = axis_.position;
  }
  if (fault_code_ != 0 || estop) enabled_ = false;
  if (quick_stop_) axis_.target = axis_.position;
  axis_.Step(dt_s, enabled_);
}

}  // namespace armeye::sim
