// armeye sim drives --config <file>: the simulated joint hardware as its own process.
#include <signal.h>
#include <unistd.h>

#include <cstring>
#include <iostream>
#include <memory>

#include "armeye/drivers/joints_config.hpp"
#include "armeye/drivers/joints_sim.hpp"
#include "command.hpp"

namespace armeye::cli {
namespace {

struct SimDrivesCliOptions {
  std::string config;
  std::string can_interface;
  std::string modbus_tcp;
  std::string control;
  int ready_fd = -1;
  std::uint64_t seed = 1;
  double duration_s = 0.0;
  bool json = false;
};

void SetupSimDrives(CLI::App& app, Run& run) {
  auto opt = std::make_shared<SimDrivesCliOptions>();
  app.add_option("--config", opt->config, "Robot configuration (joints, can, modbus, simulation)")
      ->required();
  app.add_option("--can-interface", opt->can_interface,
                 "Override can.interface, e.g. virtual:/tmp/run1/can.sock (hosts the hub)");
  app.add_option("--modbus-tcp", opt->modbus_tcp,
                 "Override modbus.tcp, e.g. 127.0.0.1:0 for a free port");
  app.add_option("--control", opt->control,
                 "Unix socket for fault commands: 'fault <type> [joint] [arg]', 'clear', 'status'");
  app.add_option("--ready-fd", opt->ready_fd,
                 "Write 'ready can=... modbus=... control=...' to this fd when serving");
  app.add_option("--seed", opt->seed, "Seed of encoder noise and frame drops");
  app.add_option("--duration", opt->duration_s, "Stop after this many seconds (0 = until SIGTERM)");
  app.add_flag("--json", opt->json, "Print the endpoints as one JSON object when ready");
  app.footer(
      "Signals: SIGTERM/SIGINT stop, SIGUSR1 injects the faults with on_signal: true, SIGUSR2 "
      "clears all faults.\n"
      "Example: armeye sim drives --config configs/sim.yaml --control /tmp/armeye-ctl.sock");
  run = [opt] {
    BusConfig config;
    try {
      config = LoadBusConfig(opt->config);
    } catch (const ConfigError& e) {
      for (const std::string& p : e.problems())
        std::cerr << "armeye: error: " << opt->config << ": " << p << "\n";
      return 1;
    }
    sigset_t set;
    sigemptyset(&set);
    for (int s : {SIGTERM, SIGINT, SIGUSR1, SIGUSR2, SIGHUP}) sigaddset(&set, s);
    pthread_sigmask(SIG_BLOCK, &set, nullptr);  // the drive threads inherit the mask
    SimDrivesOptions so;
    so.can_interface = opt->can_interface;
    so.modbus_tcp = opt->modbus_tcp;
    so.control_socket = opt->control;
    so.seed = opt->seed;
    std::unique_ptr<SimDrives> drives;
    if (Status s = SimDrives::Start(config, so, &drives); !s) throw std::runtime_error(s.message());
    const std::string ready = "ready can=" + drives->can_interface() +
                              " modbus=" + drives->modbus_tcp() +
                              " control=" + drives->control_socket() + "\n";
    if (opt->json) {
      PrintJson({{"can_interface", drives->can_interface()},
                 {"modbus_tcp", drives->modbus_tcp()},
                 {"control_socket", drives->control_socket()},
                 {"pid", getpid()}});
    } else if (opt->ready_fd < 0) {
      std::cerr << "armeye sim drives: " << ready;
    }
    if (opt->ready_fd >= 0) {
      if (write(opt->ready_fd, ready.data(), ready.size()) != static_cast<ssize_t>(ready.size())) {
        throw std::runtime_error("sim drives: cannot write the ready line to fd " +
                                 std::to_string(opt->ready_fd) + ": " + std::strerror(errno));
      }
      close(opt->ready_fd);
    }
    timespec tick{0, 100000000};
    double elapsed = 0.0;
    for (;;) {
      const int sig = sigtimedwait(&set, nullptr, &tick);
      if (sig == SIGUSR1) drives->InjectSignalFaults();
      if (sig == SIGUSR2) drives->ClearFaults();
      if (sig == SIGTERM || sig == SIGINT || sig == SIGHUP) break;
      if (sig < 0) elapsed += 0.1;
      if (opt->duration_s > 0 && elapsed >= opt->duration_s) break;
    }
    return 0;
  };
}

}  // namespace

ARMEYE_COMMAND("sim drives",
               "Simulated CiA 402 CAN drives and Modbus servos (virtual CAN bus, Modbus TCP)",
               SetupSimDrives);

}  // namespace armeye::cli
