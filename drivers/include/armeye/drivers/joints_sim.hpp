// Simulated joint hardware on the real protocols: CiA 402 drives on a CAN bus (normally the
// virtual bus, whose hub they host) and Modbus servos behind a libmodbus TCP server on 127.0.0.1.
// The JointBus implementations cannot tell them from real drives. `armeye sim drives` runs this
// in its own process; tests may run it in-process.
//
// Each axis tracks its target under the configured velocity and acceleration limits (the
// CANopen drives use the limits the master wrote to 0x607F/0x60C5/0x607D), the encoder reports
// whole counts plus Gaussian noise (simulation.noise_counts, seeded), and faults can be injected
// from the configuration (after_s, on_signal), by InjectFault or through the control socket
// (one text line per connection: "fault <type> [<joint>] [<rate or code>]", "clear", "status";
// the answer is one line, "ok ..." or "error ...").
//
// Fault effects: drop_frames = the drive drops that fraction of received RPDOs and sent TPDOs
// (Modbus: of requests, which then time out); silent_heartbeat = no more heartbeats; emcy = EMCY
// with the code and CiA 402 fault (Modbus: status fault + fault code); modbus_timeout = the
// servo no longer answers; stuck_encoder = the reported position freezes while the motor moves;
// estop = the e-stop discrete input goes to 1, the Modbus servos lose power and the CAN drives
// fault with EMCY 0x9000 (external error).
//
// Thread safety: all public methods may be called from any thread.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "armeye/drivers/joints_config.hpp"
#include "armeye/drivers/status.hpp"

namespace armeye {

struct SimDrivesOptions {
  std::string can_interface;   ///< override can.interface ("virtual:<path>" hosts the hub)
  std::string modbus_tcp;      ///< override modbus.tcp; port 0 picks a free port
  std::string control_socket;  ///< Unix stream socket for fault commands; empty = none
  std::uint64_t seed = 1;      ///< encoder noise and frame-drop randomness
};

/// Ground truth of one simulated axis (for tests and the simulator's records).
struct SimAxisState {
  std::string joint;
  double position_counts = 0.0;  ///< true motor position (not the encoder reading)
  double velocity_counts_s = 0.0;
  bool torque_on = false;
  bool fault = false;
};

class SimDrives {
 public:
  /// Starts the drives: the hub (virtual CAN), the CAN drive thread, the Modbus server thread and
  /// the control socket. Status names the endpoint that could not be set up.
  static Status Start(const BusConfig& config, const SimDrivesOptions& options,
                      std::unique_ptr<SimDrives>* drives);
  ~SimDrives();
  SimDrives(const SimDrives&) = delete;
  SimDrives& operator=(const SimDrives&) = delete;

  /// The endpoints in use (the Modbus port resolved when 0 was asked for). Empty when the
  /// configuration has no such bus.
  const std::string& can_interface() const;
  const std::string& modbus_tcp() const;
  const std::string& control_socket() const;

  Status InjectFault(const SimFault& fault);
  void ClearFaults();
  /// Injects the configured faults that have on_signal: true (SIGUSR1 in `armeye sim drives`).
  void InjectSignalFaults();
  /// Executes one control-socket command line; returns the one-line answer.
  std::string Command(const std::string& line);
  std::vector<SimAxisState> Axes() const;

  struct Impl;

 private:
  explicit SimDrives(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace armeye
