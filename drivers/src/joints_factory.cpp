#include "armeye/drivers/joints_factory.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <sstream>

#include "armeye/drivers/can_bus.hpp"
#include "armeye/drivers/canopen_joints.hpp"
#include "armeye/drivers/joints_composite.hpp"
#include "armeye/drivers/modbus_joints.hpp"

namespace armeye {

Status CreateJointBus(const BusConfig& config, std::unique_ptr<JointBus>* joints) {
  if (std::string error; !config.IsValid(&error)) {
    return Status::Error((config.source.empty() ? "" : config.source + ": ") + error);
  }
  std::vector<CompositeJointBus::Part> parts;
  const std::vector<std::size_t> on_can = config.JointsOn(JointConfig::Bus::kCan);
  const std::vector<std::size_t> on_modbus = config.JointsOn(JointConfig::Bus::kModbus);
  if (!on_can.empty()) {
    std::unique_ptr<CanBus> bus;
    if (Status s = OpenCanBus(config.can->interface, &bus); !s) return s;
    std::vector<JointConfig> js;
    for (std::size_t i : on_can) js.push_back(config.joints[i]);
    parts.push_back(
        {std::make_unique<CanOpenJointBus>(std::move(bus), *config.can, std::move(js)), on_can});
  }
  if (!on_modbus.empty()) {
    std::vector<JointConfig> js;
    for (std::size_t i : on_modbus) js.push_back(config.joints[i]);
    parts.push_back({std::make_unique<ModbusJointBus>(*config.modbus, std::move(js)), on_modbus});
  }
  if (parts.size() == 1) {
    *joints = std::move(parts.front().bus);
  } else {
    *joints = std::make_unique<CompositeJointBus>(std::move(parts));
  }
  return Status::Ok();
}

namespace {

std::string Errno(const std::string& what) {
  return what + ": " + std::strerror(errno);
}

/// The armeye executable: the option, $ARMEYE_EXE, this process when it is armeye, an armeye
/// beside this executable or in ../tools (the build tree), then $PATH.
std::string ResolveArmeye(const std::string& given) {
  if (!given.empty()) return given;
  if (const char* env = std::getenv("ARMEYE_EXE"); env && *env) return env;
  char self[4096];
  const ssize_t n = readlink("/proc/self/exe", self, sizeof self - 1);
  if (n > 0) {
    self[n] = '\0';
    const std::string path(self);
    const std::string dir = path.substr(0, path.rfind('/'));
    if (path.substr(path.rfind('/') + 1) == "armeye") return path;
    for (const std::string& c : {dir + "/armeye", dir + "/../tools/armeye"}) {
      if (access(c.c_str(), X_OK) == 0) return c;
    }
  }
  if (const char* env = std::getenv("PATH")) {
    const std::string paths = env;
    std::size_t at = 0;
    while (at <= paths.size()) {
      const std::size_t end = std::min(paths.find(':', at), paths.size());
      const std::string c = paths.substr(at, end - at) + "/armeye";
      if (end > at && access(c.c_str(), X_OK) == 0) return c;
      at = end + 1;
    }
  }
  return "/proc/self/exe";
}

}  // namespace

Status SimDrivesProcess::Start(const std::string& config_path, const Options& options,
                               std::unique_ptr<SimDrivesProcess>* out) {
  std::unique_ptr<SimDrivesProcess> p(new SimDrivesProcess());
  if (options.run_dir.empty()) {
    const char* tmp = std::getenv("TMPDIR");
    std::string templ = std::string(tmp && *tmp ? tmp : "/tmp") + "/armeye-sim-XXXXXX";
    if (!mkdtemp(templ.data())) return Status::Error(Errno("sim drives: mkdtemp(" + templ + ")"));
    p->run_dir_ = templ;
    p->own_run_dir_ = true;
  } else {
    p->run_dir_ = options.run_dir;
  }
  const std::string can = "virtual:" + p->run_dir_ + "/can.sock";
  const std::string control = p->run_dir_ + "/control.sock";
  const std::string exe = ResolveArmeye(options.armeye_path);
  if (access(exe.c_str(), X_OK) != 0) {
    return Status::Error(Errno("sim drives: armeye executable " + exe));
  }
  std::vector<std::string> args = {"armeye",    "sim",          "drives",
                                   "--config",  config_path,    "--can-interface",
                                   can,         "--modbus-tcp", options.modbus_tcp,
                                   "--control", control,        "--ready-fd",
                                   "3",         "--seed",       std::to_string(options.seed)};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  int pipe_fds[2];
  if (pipe2(pipe_fds, O_CLOEXEC) != 0) return Status::Error(Errno("sim drives: pipe2"));
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) {
    close(pipe_fds[0]);
    close(pipe_fds[1]);
    return Status::Error(Errno("sim drives: fork"));
  }
  if (pid == 0) {
    // Child: only async-signal-safe calls until exec.
    prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (getppid() != parent) _exit(127);
    sigset_t none;
    sigemptyset(&none);
    sigprocmask(SIG_SETMASK, &none, nullptr);
    signal(SIGTERM, SIG_DFL);
    signal(SIGINT, SIG_DFL);
    signal(SIGPIPE, SIG_DFL);
    if (dup2(pipe_fds[1], 3) < 0) _exit(127);
    execv(exe.c_str(), argv.data());
    _exit(127);
  }
  close(pipe_fds[1]);
  p->pid_ = pid;
  // Wait for "ready can=... modbus=... control=...".
  std::string line;
  const std::int64_t deadline = MonotonicNowNs() + std::int64_t(options.ready_timeout_ms) * 1000000;
  Status result;
  for (;;) {
    const std::int64_t left_ms = (deadline - MonotonicNowNs()) / 1000000;
    if (left_ms <= 0) {
      result = Status::Error("sim drives: not ready within " +
                             std::to_string(options.ready_timeout_ms) + " ms");
      break;
    }
    pollfd pf{pipe_fds[0], POLLIN, 0};
    if (poll(&pf, 1, static_cast<int>(left_ms)) <= 0) continue;
    char buf[256];
    const ssize_t n = read(pipe_fds[0], buf, sizeof buf);
    if (n <= 0) {
      int status = 0;
      std::string how = "closed its ready pipe";
      if (waitpid(pid, &status, 0) == pid) {
        p->pid_ = -1;
        how = WIFEXITED(status) ? "exited with status " + std::to_string(WEXITSTATUS(status))
                                : "was killed by signal " + std::to_string(WTERMSIG(status));
      }
      result = Status::Error("sim drives (" + exe + " sim drives --config " + config_path + ") " +
                             how + " before it was ready");
      break;
    }
    line.append(buf, static_cast<std::size_t>(n));
    if (line.find('\n') != std::string::npos) break;
  }
  close(pipe_fds[0]);
  if (result) {
    std::istringstream in(line);
    std::string word;
    in >> word;
    if (word != "ready") result = Status::Error("sim drives: unexpected ready line '" + line + "'");
    while (in >> word) {
      const auto eq = word.find('=');
      if (eq == std::string::npos) continue;
      const std::string k = word.substr(0, eq), v = word.substr(eq + 1);
      if (k == "can") p->can_interface_ = v;
      if (k == "modbus") p->modbus_tcp_ = v;
      if (k == "control") p->control_socket_ = v;
    }
  }
  if (!result) {
    p->Stop();
    return result;
  }
  *out = std::move(p);
  return Status::Ok();
}

SimDrivesProcess::~SimDrivesProcess() {
  Stop();
}

Status SimDrivesProcess::Stop() {
  Status result;
  if (pid_ > 0) {
    kill(pid_, SIGTERM);
    int status = 0;
    bool reaped = false;
    for (int i = 0; i < 200 && !reaped; ++i) {
      const pid_t r = waitpid(pid_, &status, WNOHANG);
      if (r == pid_ || (r < 0 && errno == ECHILD)) {
        reaped = true;
        break;
      }
      timespec ts{0, 10000000};
      nanosleep(&ts, nullptr);
    }
    if (!reaped) {
      kill(pid_, SIGKILL);
      waitpid(pid_, &status, 0);
      result = Status::Error("sim drives: did not stop within 2 s of SIGTERM; killed");
    }
    pid_ = -1;
  }
  if (own_run_dir_ && !run_dir_.empty()) {
    unlink((run_dir_ + "/can.sock").c_str());
    unlink((run_dir_ + "/control.sock").c_str());
    rmdir(run_dir_.c_str());
    own_run_dir_ = false;
  }
  return result;
}

void SimDrivesProcess::Apply(BusConfig* config) const {
  if (config->can && !can_interface_.empty()) config->can->interface = can_interface_;
  if (config->modbus && !modbus_tcp_.empty()) {
    config->modbus->tcp = modbus_tcp_;
    config->modbus->rtu.reset();
  }
}

Status SimDrivesProcess::Command(const std::string& line, std::string* answer) const {
  sockaddr_un addr;
  std::memset(&addr, 0, sizeof addr);
  addr.sun_family = AF_UNIX;
  if (control_socket_.empty() || control_socket_.size() >= sizeof addr.sun_path) {
    return Status::Error("sim drives: no usable control socket");
  }
  std::memcpy(addr.sun_path, control_socket_.c_str(), control_socket_.size() + 1);
  const int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return Status::Error(Errno("sim drives control: socket"));
  timeval tv{1, 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
  Status result;
  const std::string msg = line + "\n";
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    result = Status::Error(Errno("sim drives control " + control_socket_ + ": connect"));
  } else if (send(fd, msg.data(), msg.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(msg.size())) {
    result = Status::Error(Errno("sim drives control: send"));
  } else {
    std::string reply;
    char buf[512];
    for (;;) {
      const ssize_t n = recv(fd, buf, sizeof buf, 0);
      if (n <= 0) break;
      reply.append(buf, static_cast<std::size_t>(n));
      if (reply.find('\n') != std::string::npos) break;
    }
    if (const auto nl = reply.find('\n'); nl != std::string::npos) reply.resize(nl);
    if (reply.empty()) result = Status::Error("sim drives control: no answer within 1 s");
    *answer = reply;
  }
  close(fd);
  return result;
}

ArmBus::~ArmBus() {
  if (joints) {
    joints->Close();
    joints.reset();
  }
  sim.reset();
}

Status StartArmBus(const std::string& config_path, BusConfig* config,
                   const SimDrivesProcess::Options& options, ArmBus* arm) {
  if (config->simulation.spawn_drives) {
    if (Status s = SimDrivesProcess::Start(config_path, options, &arm->sim); !s) return s;
    arm->sim->Apply(config);
  }
  return CreateJointBus(*config, &arm->joints);
}

}  // namespace armeye
