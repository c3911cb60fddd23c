// Creating the arm's JointBus from the configuration, and running the simulated drives as a
// child process when the configuration asks for it (simulation.spawn_drives: true).
//
// Typical use in a command or daemon that needs the arm:
//
//   armeye::BusConfig config = armeye::LoadBusConfig(path);
//   armeye::ArmBus arm;
//   if (Status s = armeye::StartArmBus(path, config, {}, &arm); !s) throw ...;
//   arm.joints->Open(); arm.joints->Enable(); ... loop Read/Write ...; arm.joints->Disable();
//   // ~ArmBus closes the bus and stops `armeye sim drives` if it started it.
#pragma once

#include <sys/types.h>

#include <memory>
#include <string>

#include "armeye/drivers/joints.hpp"
#include "armeye/drivers/joints_config.hpp"

namespace armeye {

/// Builds the JointBus of `config` (not yet opened): CANopen for the CAN joints, Modbus for the
/// Modbus joints, a CompositeJointBus when both are present. Status names the bus that could not
/// be reached (e.g. the CAN interface).
Status CreateJointBus(const BusConfig& config, std::unique_ptr<JointBus>* joints);

/// `armeye sim drives` as a child process, with unique endpoints for this run.
class SimDrivesProcess {
 public:
  struct Options {
    /// The armeye executable. Empty: $ARMEYE_EXE, else this process if it is armeye, else an
    /// armeye beside this executable or in ../tools (build tree, e.g. for armeyed), else $PATH.
    std::string armeye_path;
    /// Directory for the sockets; empty = a fresh directory under $TMPDIR (or /tmp), removed
    /// when the process is stopped.
    std::string run_dir;
    /// Modbus TCP endpoint; port 0 = a free one. A restarted process passes the port its
    /// predecessor had, so that the clients' configuration stays valid.
    std::string modbus_tcp = "127.0.0.1:0";
    int ready_timeout_ms = 5000;
    std::uint64_t seed = 1;
  };
  /// Starts `armeye sim drives --config <config_path>` with a unique virtual CAN socket, Modbus
  /// TCP port 0 on 127.0.0.1 (the child reports the port it got) and a control socket, and waits
  /// until it is ready. The child dies with its parent (PR_SET_PDEATHSIG).
  static Status Start(const std::string& config_path, const Options& options,
                      std::unique_ptr<SimDrivesProcess>* process);
  /// Stop(): SIGTERM, wait up to 2 s, then SIGKILL.
  ~SimDrivesProcess();
  Status Stop();

  pid_t pid() const { return pid_; }
  const std::string& can_interface() const { return can_interface_; }  ///< "virtual:<path>"
  const std::string& modbus_tcp() const { return modbus_tcp_; }        ///< "127.0.0.1:<port>"
  const std::string& control_socket() const { return control_socket_; }
  /// Points `config`'s buses at this process's endpoints.
  void Apply(BusConfig* config) const;
  /// Sends one control-socket command ("fault emcy j2 0x2310", "clear", "status"); returns the
  /// answer line, or a Status error when the process cannot be reached within 1 s.
  Status Command(const std::string& line, std::string* answer) const;

 private:
  SimDrivesProcess() = default;
  pid_t pid_ = -1;
  std::string run_dir_;
  bool own_run_dir_ = false;
  std::string can_interface_, modbus_tcp_, control_socket_;
};

/// The arm's joints, with the simulated drives behind them when they were spawned.
struct ArmBus {
  std::unique_ptr<SimDrivesProcess> sim;  ///< null unless simulation.spawn_drives
  std::unique_ptr<JointBus> joints;
  ArmBus() = default;
  ArmBus(ArmBus&&) = default;
  ArmBus& operator=(ArmBus&&) = default;
  ~ArmBus();  ///< closes joints first, then stops sim
};

/// CreateJointBus, after starting SimDrivesProcess when config.simulation.spawn_drives (then
/// `config` is updated to the child's endpoints). `config_path` is what the child reads.
Status StartArmBus(const std::string& config_path, BusConfig* config,
                   const SimDrivesProcess::Options& options, ArmBus* arm);

}  // namespace armeye
