// Runs the built armeye CLI from integration tests and captures its exit code and output; runs
// long-lived processes (armeyed, a background request) as Child processes that never outlive a
// test; puts DDS on loopback with a test-unique domain.
#pragma once

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace armeye::testing {

struct CliResult {
  int exit_code = -1;
  std::string out;  ///< stdout
  std::string err;  ///< stderr
};

/// Runs `armeye <args>` (args already shell-quoted by the caller) with stdin closed.
inline CliResult RunCli(const std::string& args) {
  static int counter = 0;
  const std::filesystem::path err_path =
      std::filesystem::temp_directory_path() /
      ("armeye_cli_err_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
  const std::string cmd =
      std::string(ARMEYE_CLI) + " " + args + " </dev/null 2>'" + err_path.string() + "'";
  CliResult r;
  FILE* pipe = ::popen(cmd.c_str(), "r");
  if (pipe == nullptr) return r;
  std::array<char, 4096> buf;
  std::size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), pipe)) > 0) r.out.append(buf.data(), n);
  const int status = ::pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream in(err_path);
  r.err.assign(std::istreambuf_iterator<char>(in), {});
  std::filesystem::remove(err_path);
  return r;
}

inline std::string Quote(const std::filesystem::path& p) {
  return "'" + p.string() + "'";
}

/// Cyclone DDS on loopback only (configs/cyclonedds-loopback.xml) and a ROS_DOMAIN_ID unique to
/// this test process (from its pid and a random draw, in [1, 200]), for it and its children.
/// Returns the domain; the same on every call.
inline int UseLoopbackDds() {
  static const int domain = [] {
    const std::string uri =
        std::string("file://") + ARMEYE_SOURCE_DIR + "/configs/cyclonedds-loopback.xml";
    ::setenv("CYCLONEDDS_URI", uri.c_str(), 1);
    std::random_device rd;
    const int d = 1 + static_cast<int>((static_cast<unsigned>(::getpid()) + rd() % 7) % 200);
    ::setenv("ROS_DOMAIN_ID", std::to_string(d).c_str(), 1);
    return d;
  }();
  return domain;
}

/// Direct children of `parent` (from /proc/<pid>/stat).
inline std::vector<pid_t> ChildrenOf(pid_t parent) {
  std::vector<pid_t> kids;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator("/proc", ec)) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream stat(e.path() / "stat");
    std::string line;
    std::getline(stat, line);
    const auto close = line.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream rest(line.substr(close + 2));
    char state = 0;
    pid_t ppid = 0;
    rest >> state >> ppid;
    if (ppid == parent) kids.push_back(static_cast<pid_t>(std::stoi(name)));
  }
  return kids;
}

/// A child process (argv[0] a path), stdout and stderr into `log`, stdin closed. Unless it was
/// waited for, the destructor SIGKILLs it and its direct children (e.g. the simulated drives
/// armeyed spawned) and reaps it.
class Child {
 public:
  Child(const std::vector<std::string>& argv, const std::filesystem::path& log) {
    pid_ = ::fork();
    if (pid_ == 0) {
      std::FILE* f = std::fopen(log.c_str(), "w");
      if (f) {
        ::dup2(::fileno(f), 1);
        ::dup2(::fileno(f), 2);
      }
      std::FILE* null = std::fopen("/dev/null", "r");
      if (null) ::dup2(::fileno(null), 0);
      std::vector<char*> args;
      for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
      args.push_back(nullptr);
      ::execv(args[0], args.data());
      ::_exit(127);
    }
  }
  ~Child() {
    if (pid_ <= 0) return;
    for (pid_t c : ChildrenOf(pid_)) ::kill(c, SIGKILL);
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  pid_t pid() const { return pid_; }
  bool running() const { return pid_ > 0; }

  /// Waits up to timeout_s for the exit: its status (128 + signal when killed), -1 on timeout.
  /// *seconds (may be null) is how long it took.
  int Wait(double timeout_s, double* seconds = nullptr) {
    using Clock = std::chrono::steady_clock;
    const auto t0 = Clock::now();
    while (pid_ > 0 && std::chrono::duration<double>(Clock::now() - t0).count() < timeout_s) {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        if (seconds) *seconds = std::chrono::duration<double>(Clock::now() - t0).count();
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return -1;
  }
  /// Sends `sig`, then Wait.
  int SignalAndWait(int sig, double timeout_s, double* seconds = nullptr) {
    if (pid_ > 0) ::kill(pid_, sig);
    return Wait(timeout_s, seconds);
  }

 private:
  pid_t pid_ = -1;
};

/// The whole text of a file ("" when it cannot be read).
inline std::string ReadText(const std::filesystem::path& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), {});
}

}  // namespace armeye::testing
