// Models behind the simulated drives (internal to armeye_drivers): an axis under velocity and
// acceleration limits, a CiA 402 CANopen drive with its object dictionary, and a Modbus servo
// with its register image. Pure logic driven by frames/registers and time steps; the threads and
// sockets are in sim_drives_server.cpp.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "armeye/drivers/joints_config.hpp"
#include "armeye/protocols/canopen.hpp"
#include "armeye/protocols/cia402.hpp"
#include "armeye/protocols/modbus_registers.hpp"

namespace armeye::sim {

/// Position tracking under limits (counts, counts/s, counts/s^2).
class Axis {
 public:
  double position = 0.0;
  double velocity = 0.0;
  double target = 0.0;
  double max_velocity = 1.0;
  double max_acceleration = 1.0;
  double min_position = -1e18;
  double max_position = 1e18;

  /// Advances dt seconds. With torque off the brake holds (velocity 0, target follows position).
  void Step(double dt_s, bool torque_on);
  bool Stopped() const { return velocity == 0.0; }
  /// Target clamped to the software limits; true when clamping was needed.
  bool SetTarget(double counts);
};

/// Encoder reading: whole counts of the true position plus noise, or frozen when stuck.
struct Encoder {
  double noise_counts = 0.0;
  bool stuck = false;
  std::int32_t stuck_value = 0;
  std::int32_t Read(double position, std::mt19937_64& rng);
};

/// Faults currently active on one joint's drive.
struct FaultState {
  double drop_rate = 0.0;
  double corrupt_rate = 0.0;  ///< fraction of outgoing frames / replies scrambled
  bool silent_heartbeat = false;
  bool modbus_timeout = false;
  bool stuck_encoder = false;
  std::optional<std::uint16_t> pending_fault_code;  ///< raise this fault at the next step
};

class CanopenDrive {
 public:
  CanopenDrive(const JointConfig& joint, double noise_counts);
  const std::string& joint() const { return joint_name_; }
  std::uint8_t node() const { return node_; }

  /// Handles one received frame; frames to send are appended to *out.
  void OnFrame(const can::Frame& f, double now_s, std::mt19937_64& rng,
               std::vector<can::Frame>* out);
  /// Physics, automatic state transitions, heartbeat and pending faults.
  void Step(double now_s, double dt_s, std::mt19937_64& rng, std::vector<can::Frame>* out);
  /// Boot-up heartbeat (on start).
  void Boot(double now_s, std::vector<can::Frame>* out);
  /// As CiA 402 drives supervise their master (0x6007 abort connection option): operation
  /// enabled and no SYNC for this long, the drive holds and raises kSyncLossFaultCode.
  static constexpr double kSyncTimeoutS = 0.15;
  static constexpr std::uint16_t kSyncLossFaultCode = 0x8130;  // life guard / heartbeat error

  FaultState faults;
  const Axis& axis() const { return axis_; }
  cia402::State state() const { return sm_.state(); }

 private:
  struct Entry {
    std::uint32_t value = 0;
    std::uint8_t size = 4;
    bool writable = false;
    bool mappable = false;
  };
  static std::uint32_t Key(std::uint16_t index, std::uint8_t sub) {
    return (std::uint32_t(index) << 8) | sub;
  }
  Entry* Find(std::uint16_t index, std::uint8_t sub);
  std::uint32_t Get(std::uint16_t index, std::uint8_t sub);
  void Set(std::uint16_t index, std::uint8_t sub, std::uint32_t value);
  std::uint32_t SdoWrite(std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                         std::uint8_t size);  ///< 0 or an abort code
  std::vector<canopen::PdoMapEntry> Mapping(std::uint16_t mapping_index);
  void OnSync(std::mt19937_64& rng, std::vector<can::Frame>* out);
  void RaiseFault(std::uint16_t code, std::vector<can::Frame>* out);
  bool Drop(std::mt19937_64& rng);

  std::string joint_name_;
  std::uint8_t node_;
  std::map<std::uint32_t, Entry> od_;
  canopen::NmtState nmt_ = canopen::NmtState::kPreOperational;
  cia402::DriveStateMachine sm_;
  Axis axis_;
  Encoder encoder_;
  std::optional<std::vector<std::uint32_t>> pending_rpdo_;
  double last_heartbeat_s_ = -1e9;
  int sync_count_ = 0;
  double last_sync_s_ = -1e9;
  bool was_enabled_ = false;
};

class ModbusServo {
 public:
  ModbusServo(const JointConfig& joint, const modbus::RegisterMap& map, double noise_counts);
  const std::string& joint() const { return joint_name_; }
  int unit() const { return unit_; }
  /// Writes the feedback registers into the register table (holding registers from address 0).
  void PublishFeedback(std::uint16_t* table, std::size_t size, std::mt19937_64& rng);
  /// Applies control word and target read from the register table after a write request.
  void ApplyCommand(const std::uint16_t* table, std::size_t size);
  /// A request addressed to this unit arrived (read or write): feeds the watchdog.
  void NoteTraffic() { since_traffic_s_ = 0.0; }
  void Step(double dt_s, bool estop);
  /// Communication watchdog, as servo drives have: enabled and no request for this long, the
  /// servo holds where it is and raises kCommLossFaultCode (it cannot be told to stop).
  static constexpr double kCommTimeoutS = 0.15;
  static constexpr std::uint16_t kCommLossFaultCode = 0x8130;  // as CiA 402's guarding error

  FaultState faults;
  const Axis& axis() const { return axis_; }
  bool torque_on() const { return enabled_; }
  bool fault() const { return fault_code_ != 0; }

 private:
  std::string joint_name_;
  int unit_;
  modbus::RegisterMap map_;
  Axis axis_;
  Encoder encoder_;
  std::uint16_t control_ = 0;
  bool enabled_ = false;
  bool quick_stop_ = false;
  std::uint16_t fault_code_ = 0;
  double since_traffic_s_ = 0.0;
};

}  // namespace armeye::sim
