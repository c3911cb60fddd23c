// armeyed --config <file> [--state-dir <dir>] [--check]: the armeye service.
//
// Start-up: the configuration is validated (every problem one line naming the key, exit 1),
// DDS comes up, the arm is opened (inactive) and, with daemon.auto_activate, enabled (active);
// then READY=1. SIGTERM or SIGINT: motion stops, drives are disabled, finalized is published,
// STOPPING=1, exit 0 within 2 s.
#include <pthread.h>
#include <signal.h>

#include <atomic>
#include <cstdlib>
#include <iostream>
#include <thread>

#include <CLI/CLI.hpp>

#include "armeye/core/heap.hpp"
#include "armeye/daemon/daemon.hpp"

namespace {

int RunDaemon(const std::string& config_path, const std::string& state_dir_option, bool check) {
  using namespace armeye::daemon;
  std::vector<std::string> problems;
  DaemonConfig config = LoadDaemonConfig(config_path, &problems);
  if (!state_dir_option.empty()) {
    config.state_dir = state_dir_option;
  } else if (const char* sd = std::getenv("STATE_DIRECTORY"); sd != nullptr && *sd != '\0') {
    // systemd's StateDirectory= (the first entry when several are given).
    const std::string dirs = sd;
    config.state_dir = dirs.substr(0, dirs.find(':'));
  }
  for (const std::string& p : config.Problems(AvailableDepthMethods(), AvailableHandleMethods(),
                                              AvailableObjectMethods(), AvailablePixelMethods())) {
    problems.push_back(p);
  }
  if (!problems.empty()) {
    for (const std::string& p : problems)
      std::cerr << "armeyed: " << config_path << ": " << p << "\n";
    return 1;
  }
  if (check) {
    std::cout << "armeyed: " << config_path << ": configuration is valid\n";
    return 0;
  }
  const int domain = config.domain_id ? *config.domain_id : DomainIdFromEnvironment();

  // Block the stop signals in every thread (DDS creates its own) and wait for them in one.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGTERM);
  sigaddset(&stop_signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
  std::atomic<bool> stop{false};
  std::thread signal_thread([&] {
    int sig = 0;
    sigwait(&stop_signals, &sig);
    if (sig == SIGTERM || sig == SIGINT) {
      Log(LogLevel::kInfo, std::string("received ") + (sig == SIGTERM ? "SIGTERM" : "SIGINT"));
    }
    stop = true;
  });
  signal_thread.detach();

  ServiceNotifier notifier;
  DdsNode dds(domain);
  Daemon daemon(config, MakeParts(config), dds, &notifier);
  Log(LogLevel::kInfo,
      "starting: domain " + std::to_string(domain) + ", state " + config.state_dir.string(),
      {{"ARMEYE_CONFIG", config_path}, {"ARMEYE_DOMAIN", std::to_string(domain)}});
  if (armeye::Status s = daemon.Start(); !s) {
    Log(LogLevel::kError, "start-up fault (recover by request or restart): " + s.message());
  }
  notifier.Ready(StateName(daemon.state()));
  daemon.Run(stop);
  if (!daemon.Shutdown(1.5)) {
    Log(LogLevel::kWarning, "the running request did not stop in time; exiting anyway");
    std::cerr.flush();
    std::_Exit(0);
  }
  Log(LogLevel::kInfo, "finalized");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // Before any thread allocates: each scan reuses the previous one's pages (core/heap.hpp).
  armeye::RetainHeapForReuse();
  CLI::App app{"armeyed: the armeye service (scan requests over DDS, ROS 2 compatible)", "armeyed"};
  std::string config, state_dir;
  bool check = false;
  app.add_option("--config", config, "Robot configuration (daemon: and dds: sections)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--state-dir", state_dir,
                 "Where scans are saved (default: $STATE_DIRECTORY, else daemon.state_dir)");
  app.add_flag("--check", check, "Validate the configuration and exit");
  app.footer(
      "Environment: ROS_DOMAIN_ID (DDS domain), CYCLONEDDS_URI (network).\n"
      "Example: armeyed --config configs/daemon.yaml --state-dir /tmp/armeyed");
  CLI11_PARSE(app, argc, argv);
  try {
    return RunDaemon(config, state_dir, check);
  } catch (const std::exception& e) {
    std::cerr << "armeyed: error: " << e.what() << "\n";
    return 1;
  }
}
