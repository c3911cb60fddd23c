// Helpers for the JointBus tests: configurations with endpoints unique to the test process and a
// bounded control loop.
#pragma once

#include <unistd.h>

#include <atomic>
#include <cmath>
#include <ctime>
#include <functional>
#include <string>
#include <vector>

#include "armeye/drivers/can_bus.hpp"
#include "armeye/drivers/joints.hpp"
#include "armeye/drivers/joints_config.hpp"

namespace armeye::testing {

inline std::string UniqueSocketPath(const std::string& tag) {
  static std::atomic<int> counter{0};
  return "/tmp/armeye-test-" + tag + "-" + std::to_string(getpid()) + "-" +
         std::to_string(counter++) + ".sock";
}

/// Two CAN joints (nodes 1, 2) and two Modbus joints (units 4, 5) of the simulated arm.
inline std::string ArmYaml(const std::string& can_socket, const std::string& word_order = "big",
                           bool with_can = true, bool with_modbus = true) {
  std::string y = "robot: {name: test}\njoints:\n";
  if (with_can) {
    y += "  - {name: j1, bus: can, node_id: 1, counts_per_rev: 16384, gear_ratio: 100, min_rad: "
         "-2, max_rad: 2, max_velocity_rad_s: 2.0, max_acceleration_rad_s2: 8.0}\n"
         "  - {name: j2, bus: can, node_id: 2, counts_per_rev: 16384, gear_ratio: -100, "
         "zero_offset_counts: 1000, min_rad: -2, max_rad: 2, max_velocity_rad_s: 2.0, "
         "max_acceleration_rad_s2: 8.0}\n";
  }
  if (with_modbus) {
    y += "  - {name: j4, bus: modbus, unit_id: 4, counts_per_rev: 10000, gear_ratio: 50, min_rad: "
         "-2, max_rad: 2, max_velocity_rad_s: 2.0, max_acceleration_rad_s2: 8.0}\n"
         "  - {name: j5, bus: modbus, unit_id: 5, counts_per_rev: 10000, gear_ratio: 50, "
         "zero_offset_counts: -500, min_rad: -3, max_rad: 3, max_velocity_rad_s: 2.0, "
         "max_acceleration_rad_s2: 8.0}\n";
  }
  if (with_can) {
    y += "can: {interface: \"virtual:" + can_socket +
         "\", sync_period_us: 4000, heartbeat_period_ms: 20, heartbeat_timeout_ms: 150, "
         "pdo_timeout_cycles: 8}\n";
  }
  if (with_modbus) {
    y += "modbus: {tcp: \"127.0.0.1:0\", timeout_ms: 50, retries: 1, word_order: " + word_order +
         ", estop_discrete_input: 2}\n";
  }
  y += "simulation: {spawn_drives: false, drives: {noise_counts: 0.5}}\n";
  return y;
}

inline void SleepMs(double ms) {
  timespec ts{static_cast<time_t>(ms / 1000), static_cast<long>(std::fmod(ms, 1000.0) * 1e6)};
  nanosleep(&ts, nullptr);
}

/// Runs up to `max_cycles` 4 ms cycles (Read, then Write of target(t) unless null) until
/// `done(states, status)` says stop. Returns the last Read status.
inline Status RunCycles(
    JointBus& bus, int max_cycles, const std::function<std::vector<double>(double t_s)>& target,
    const std::function<bool(const std::vector<JointState>&, const Status&)>& done,
    std::vector<JointState>* states, int* cycles_run = nullptr) {
  const std::int64_t t0 = MonotonicNowNs();
  Status s;
  int i = 0;
  for (; i < max_cycles; ++i) {
    s = bus.Read(states);
    if (done(*states, s)) break;
    if (target) bus.Write(target(double(MonotonicNowNs() - t0) * 1e-9));
    SleepMs(4);
  }
  if (cycles_run) *cycles_run = i;
  return s;
}

}  // namespace armeye::testing
