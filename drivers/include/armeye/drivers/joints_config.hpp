// The bus part of an armeye configuration file: the joints, the CAN and Modbus buses they are on
// and the simulated drives. Other areas read their own keys of the same YAML file (kinematics,
// camera, scanner, daemon, ...); unknown top-level keys are therefore allowed, unknown keys inside
// the sections read here are problems (they are usually typos).
//
//   robot:      {name}
//   joints:     [{name, bus: can|modbus, node_id | unit_id, counts_per_rev, gear_ratio,
//                 zero_offset_counts, min_rad, max_rad, max_velocity_rad_s,
//                 max_acceleration_rad_s2}]  (limits may be *_deg instead of *_rad)
//   can:        {interface: "virtual:<socket path>" | "can0", sync_period_us,
//                heartbeat_timeout_ms, heartbeat_period_ms, sdo_timeout_ms, pdo_timeout_cycles}
//   modbus:     {tcp: "host:port" | rtu: {device, baud, parity, data_bits, stop_bits},
//                timeout_ms, retries, word_order: big|little,
//                registers: {control_word, target, status_word, actual_position,
//                            actual_velocity, fault_code}, estop_discrete_input, estop_unit_id}
//   simulation: {spawn_drives, drives: {noise_counts, faults: [{joint, type, after_s,
//                on_signal, rate, code}]}}
//
// Environment overrides (for parallel runs): ARMEYE_CAN_INTERFACE replaces can.interface and
// ARMEYE_MODBUS_TCP replaces modbus.tcp.
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "armeye/protocols/modbus_registers.hpp"

namespace YAML {
class Node;
}

namespace armeye {

/// One joint and how its encoder counts map to radians at the joint:
/// position_rad = (counts - zero_offset_counts) * 2 pi / (counts_per_rev * gear_ratio),
/// counts_per_rev at the motor (encoder resolution), gear_ratio = motor turns per joint turn
/// (negative when the gearbox reverses).
struct JointConfig {
  enum class Bus { kCan, kModbus };
  std::string name;
  Bus bus = Bus::kCan;
  int node_id = 0;  ///< CANopen node 1..127
  int unit_id = 0;  ///< Modbus unit 1..247
  double counts_per_rev = 0.0;
  double gear_ratio = 1.0;
  std::int64_t zero_offset_counts = 0;
  double min_rad = 0.0;
  double max_rad = 0.0;
  double max_velocity_rad_s = 0.0;
  double max_acceleration_rad_s2 = 0.0;

  double CountsPerRad() const;
  /// Nearest count of a joint angle, saturated to the i32 range the drives use.
  std::int32_t ToCounts(double position_rad) const;
  double ToRad(std::int64_t counts) const;
  /// Velocity or acceleration in counts/s (or counts/s^2) of a rad/s value (magnitude).
  double RateToCounts(double rate_rad) const;
};

struct CanConfig {
  std::string interface;
  int sync_period_us = 4000;       ///< SYNC producer period = control cycle (250 Hz)
  int heartbeat_timeout_ms = 100;  ///< consumer: fault when no heartbeat for this long
  int heartbeat_period_ms = 20;    ///< written to each drive's 0x1017
  int sdo_timeout_ms = 100;        ///< per expedited transfer (set-up only)
  int pdo_timeout_cycles = 5;      ///< consecutive SYNCs without a TPDO before a fault
};

struct ModbusRtuConfig {
  std::string device;
  int baud = 115200;
  char parity = 'N';  ///< 'N', 'E' or 'O'
  int data_bits = 8;
  int stop_bits = 1;
};

struct ModbusConfig {
  std::string tcp;  ///< "host:port"; empty when rtu is set
  std::optional<ModbusRtuConfig> rtu;
  int timeout_ms = 5;  ///< response timeout per request
  int retries = 1;     ///< extra attempts per request before the joint is reported faulty
  modbus::RegisterMap registers;
  int estop_discrete_input = -1;  ///< discrete input address; 1 = emergency stop; -1 = none
  int estop_unit_id = -1;         ///< unit holding it; -1 = the first Modbus joint's unit
  /// host and port of `tcp`; false if it is not "host:port".
  bool SplitTcp(std::string* host, int* port) const;
};

/// A fault the simulated drives inject.
struct SimFault {
  /// kCorruptFrames: CAN, the joint's frames go out with a wrong length and scrambled bytes;
  /// Modbus, the servo answers with bytes that are no valid reply. kBusOff: the CAN bus goes
  /// bus-off (an error frame to every node, then silence until cleared).
  enum class Type {
    kDropFrames,
    kSilentHeartbeat,
    kEmcy,
    kModbusTimeout,
    kStuckEncoder,
    kEstop,
    kCorruptFrames,
    kBusOff
  };
  std::string joint;  ///< joint name; empty for kEstop and kBusOff
  Type type = Type::kEmcy;
  double after_s = -1.0;        ///< seconds after start; < 0 = not on a timer
  bool on_signal = false;       ///< armed by SIGUSR1 (SIGUSR2 clears every fault)
  double rate = 1.0;            ///< kDropFrames, kCorruptFrames: fraction of frames affected
  std::uint16_t code = 0x2310;  ///< kEmcy: the error code sent (Modbus: the fault code)
  /// kEstop and kBusOff concern every joint and name none.
  bool IsBusWide() const { return type == Type::kEstop || type == Type::kBusOff; }
};
const char* ToString(SimFault::Type t);
bool ParseSimFaultType(const std::string& text, SimFault::Type* type);

struct SimulationConfig {
  bool spawn_drives = false;
  double noise_counts = 0.0;  ///< encoder noise, standard deviation in counts
  /// > 0: the drives' bus threads run SCHED_FIFO at this priority when the system allows it.
  /// Real drives compute on their own processors; on a loaded host a simulated drive that is
  /// not scheduled for 40 ms goes silent on the bus like a failing one would.
  int realtime_priority = 0;
  std::vector<SimFault> faults;
};

struct BusConfig {
  std::string source;  ///< file it was read from
  std::string robot_name;
  std::vector<JointConfig> joints;
  std::optional<CanConfig> can;
  std::optional<ModbusConfig> modbus;
  SimulationConfig simulation;

  /// Every problem, one sentence each naming the key ("joints[2].gear_ratio: ..."); empty = ok.
  std::vector<std::string> Problems() const;
  bool IsValid(std::string* error) const;
  std::vector<std::size_t> JointsOn(JointConfig::Bus bus) const;
};

/// Configuration problems, one line per problem in problems() (what() joins them).
class ConfigError : public std::runtime_error {
 public:
  ConfigError(const std::string& source, std::vector<std::string> problems);
  const std::vector<std::string>& problems() const { return problems_; }

 private:
  std::vector<std::string> problems_;
};

/// Reads the bus sections of a YAML document; problems are appended (key-named sentences).
BusConfig ParseBusConfig(const YAML::Node& root, const std::string& source,
                         std::vector<std::string>* problems);
/// Loads a file, applies the environment overrides and validates. Throws ConfigError (every
/// problem) or std::runtime_error (unreadable file, YAML syntax with line number).
BusConfig LoadBusConfig(const std::string& path);
/// Same from YAML text (tests).
BusConfig LoadBusConfigFromString(const std::string& yaml, const std::string& source = "<string>");

}  // namespace armeye
