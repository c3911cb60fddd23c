// End to end on the simulated robot: armeyed with the simulated drives of configs/sim.yaml
// (spawned, real CANopen and Modbus on the wire), re-processing a rendered door scan with the
// default depth and handle methods, over loopback DDS. A door request gives the handle within
// 10 mm of the truth; the joint states come from the drives; killing the drives faults the daemon
// and the fault is published; SIGTERM ends it cleanly. Bounded in time; every child is killed.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "armeye/io/json.hpp"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

void UseLoopbackDds() {
  setenv("CYCLONEDDS_URI",
         (std::string("file://") + ARMEYE_SOURCE_DIR + "/configs/cyclonedds-loopback.xml").c_str(),
         1);
  std::random_device rd;
  setenv("ROS_DOMAIN_ID", std::to_string(1 + rd() % 100).c_str(), 1);
  setenv("ARMEYE_CLI", ARMEYE_CLI, 1);
}

struct Output {
  int exit_code = -1;
  std::string out;  ///< stdout, then stderr after a line "--- stderr" when there was any
};

Output RunShell(const std::string& cmd) {
  const std::string err =
      (fs::temp_directory_path() / ("armeye_cli_stderr_" + std::to_string(getpid()))).string();
  std::FILE* p = popen((cmd + " 2>" + err).c_str(), "r");
  Output o;
  std::array<char, 4096> buf;
  while (std::fgets(buf.data(), buf.size(), p)) o.out += buf.data();
  const int status = pclose(p);
  o.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  if (o.exit_code == 1) {
    std::ifstream e(err);
    o.out += "--- stderr\n" + std::string((std::istreambuf_iterator<char>(e)), {});
  }
  return o;
}

/// Direct children of `parent` (from /proc/<pid>/stat).
std::vector<pid_t> Children(pid_t parent) {
  std::vector<pid_t> kids;
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream stat(e.path() / "stat");
    std::string line;
    std::getline(stat, line);
    const auto close = line.rfind(')');
    if (close == std::string::npos) continue;
    std::istringstream rest(line.substr(close + 2));
    char state;
    pid_t ppid = 0;
    rest >> state >> ppid;
    if (ppid == parent) kids.push_back(static_cast<pid_t>(std::stoi(name)));
  }
  return kids;
}

class Daemon {
 public:
  Daemon(const fs::path& config, const fs::path& log) {
    pid_ = fork();
    if (pid_ == 0) {
      std::FILE* f = std::fopen(log.c_str(), "w");
      dup2(fileno(f), 1);
      dup2(fileno(f), 2);
      execl(ARMEYED, ARMEYED, "--config", config.c_str(), nullptr);
      _exit(127);
    }
  }
  ~Daemon() {
    if (pid_ <= 0) return;
    for (pid_t c : Children(pid_)) kill(c, SIGKILL);
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
  }
  pid_t pid() const { return pid_; }
  int Terminate(double timeout_s, double* seconds) {
    kill(pid_, SIGTERM);
    const auto t0 = Clock::now();
    while (std::chrono::duration<double>(Clock::now() - t0).count() < timeout_s) {
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        *seconds = std::chrono::duration<double>(Clock::now() - t0).count();
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return -1;
  }

 private:
  pid_t pid_ = -1;
};

TEST(DaemonSim, DoorRequestOnTheSimulatedRobotFindsTheHandleAndADriveFaultIsPublished) {
  UseLoopbackDds();
  const fs::path root =
      fs::temp_directory_path() / ("armeye_daemon_sim_" + std::to_string(getpid()));
  fs::remove_all(root);
  fs::create_directories(root);
  const std::string cli = ARMEYE_CLI;
  const fs::path scene = fs::path(ARMEYE_SOURCE_DIR) / "configs/scenes/door/wood-lever.yaml";
  ASSERT_EQ(RunShell(cli + " sim render " + scene.string() + " --out " + (root / "door").string())
                .exit_code,
            0);

  // configs/sim.yaml (the robot and its simulated drives) plus armeyed's sections. The bus
  // timeouts are widened: CI shares two cores between the drives, the daemon's reconstruction and
  // other jobs, and a 3 ms Modbus timeout then faults the arm (which the daemon reports
  // correctly, but this test is about the request path).
  std::ifstream sim(fs::path(ARMEYE_SOURCE_DIR) / "configs/sim.yaml");
  std::stringstream text;
  text << sim.rdbuf();
  std::string robot = text.str();
  // Sets the value of the first "<key>: <number>" line (sim.yaml's own values may change).
  auto widen = [&](const std::string& key, const std::string& value) {
    const auto at = robot.find("\n  " + key + ":");
    ASSERT_NE(at, std::string::npos) << key;
    const auto begin = at + key.size() + 4;
    const auto end = robot.find_first_of(" \n#", begin + 1);
    robot.replace(begin, end - begin, " " + value);
  };
  widen("timeout_ms", "100");  // modbus.timeout_ms
  widen("heartbeat_timeout_ms", "1000");
  std::stringstream config;
  config << robot
         << "\ndaemon:\n"
            "  state_dir: state\n"
            "  arm: {driver: buses}\n"
            "  acquisition: {source: replay, replay_scan: door}\n"
            "  processing: {depth: fast, handle: thesis}\n";
  std::ofstream(root / "robot.yaml") << config.str();

  Daemon daemon(root / "robot.yaml", root / "armeyed.log");
  const Output door = RunShell(cli + " request door --json --timeout 60 --id door-1");
  ASSERT_EQ(door.exit_code, 0) << door.out;
  const nlohmann::json j = nlohmann::json::parse(door.out);
  ASSERT_EQ(j["handles"].size(), 1u) << door.out;
  const armeye::HandleTruth truth = armeye::ReadHandleJson(root / "door/gt/handle.json");
  Eigen::Vector3d center;
  for (int k = 0; k < 3; ++k) center[k] = j["handles"][0]["center_base_m"][k].get<double>();
  EXPECT_LT((center - truth.box.center_m).norm(), 0.010)
      << "centre " << center.transpose() << " truth " << truth.box.center_m.transpose();
  EXPECT_TRUE(fs::exists(fs::path(j["scan_dir"].get<std::string>()) / "results/handle.json"));

  const Output joints = RunShell(cli + " listen joint_states --count 1 --duration 10 --json");
  ASSERT_EQ(joints.exit_code, 0);
  const nlohmann::json js = nlohmann::json::parse(joints.out);
  ASSERT_EQ(js["samples"].size(), 1u) << joints.out;
  EXPECT_EQ(js["samples"][0]["data"]["name"].size(), 5u);
  EXPECT_EQ(js["samples"][0]["data"]["name"][1], "shoulder");

  // Kill the simulated drives: heartbeats stop, the Modbus servos stop answering.
  const std::vector<pid_t> drives = Children(daemon.pid());
  ASSERT_FALSE(drives.empty());
  for (pid_t d : drives) kill(d, SIGKILL);
  bool faulted = false;
  const auto deadline = Clock::now() + std::chrono::seconds(15);
  while (!faulted && Clock::now() < deadline) {
    const Output s = RunShell(cli + " listen status --count 1 --duration 2 --json --volatile");
    if (s.exit_code != 0) continue;
    const nlohmann::json st = nlohmann::json::parse(s.out);
    for (const auto& sample : st["samples"]) {
      faulted = faulted || (sample["data"]["state"] == "error" &&
                            !sample["data"]["fault"].get<std::string>().empty());
    }
  }
  EXPECT_TRUE(faulted);
  const Output refused = RunShell(cli + " request door --json --timeout 20");
  EXPECT_EQ(refused.exit_code, 3);
  EXPECT_NE(refused.out.find("send RECOVER"), std::string::npos) << refused.out;

  double seconds = 0.0;
  EXPECT_EQ(daemon.Terminate(2.0, &seconds), 0);
  EXPECT_LT(seconds, 2.0);
}

}  // namespace
