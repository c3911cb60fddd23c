// The seam between the arm and its joint hardware: a set of joints on one bus.
//
// Implementations: CANopen CiA 402 drives over a CanBus, Modbus servos, and composites of
// several (joints 1-3 on CAN, 4-5 on Modbus), all created from configuration. The simulated
// drives are separate processes speaking the same protocols, so the same implementations talk
// to them. Lifecycle as ros2_control's: Open (communication up, states readable), Enable
// (power stage on, commands apply), Disable (stopped, power off), Close.
//
// Not thread-safe: one control thread owns a JointBus.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "armeye/drivers/status.hpp"

namespace armeye {

struct JointState {
  double position_rad = 0.0;  ///< after gear ratio, at the joint
  double velocity_rad_s = 0.0;
  bool enabled = false;  ///< CiA 402 "operation enabled" / servo on
  bool fault = false;
  std::string fault_text;     ///< e.g. "EMCY 0x2310 over-current", "heartbeat lost"
  std::int64_t stamp_ns = 0;  ///< CLOCK_MONOTONIC time the reading arrived
};

class JointBus {
 public:
  virtual ~JointBus() = default;
  virtual std::size_t size() const = 0;
  virtual const std::vector<std::string>& names() const = 0;
  /// Brings communication up (CANopen: NMT start, SDO set-up; Modbus: connect). Error when a
  /// joint does not answer. A drive that answers but is already in fault opens: the fault stays
  /// latched (Read reports it, Enable refuses) until ResetFaults.
  virtual Status Open() = 0;
  /// Power state machine to operation enabled; targets start at the measured positions.
  virtual Status Enable() = 0;
  /// Safe stop: hold position, then disable the power stage.
  virtual Status Disable() = 0;
  virtual Status ResetFaults() = 0;
  /// One control cycle's readings (size() entries). A fault on any joint is a non-ok Status
  /// whose message names the joint, and the joint's state says which fault.
  virtual Status Read(std::vector<JointState>* states) = 0;
  /// One control cycle's setpoints (size() entries), already inside the limits.
  virtual Status Write(const std::vector<double>& target_position_rad) = 0;
  virtual void Close() = 0;
};

}  // namespace armeye
