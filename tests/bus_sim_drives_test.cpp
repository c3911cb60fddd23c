// End to end: the arm's JointBus (CANopen + Modbus composite) against `armeye sim drives` running
// as its own process, each injected fault reported naming the joint and stopping the arm; and
// `armeye joints` spawning the drives itself.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "armeye/drivers/can_bus.hpp"
#include "armeye/drivers/joints_factory.hpp"

namespace armeye {
namespace {

using ::testing::HasSubstr;

const std::string kSimYaml = std::string(ARMEYE_SOURCE_DIR) + "/configs/sim.yaml";

void SleepMs(int ms) {
  timespec ts{ms / 1000, (ms % 1000) * 1000000L};
  nanosleep(&ts, nullptr);
}

struct CommandResult {
  int exit_code = -1;
  std::string out, err;
};

CommandResult RunCli(const std::string& args) {
  char err_path[] = "/tmp/armeye-bus-test-XXXXXX";
  const int fd = mkstemp(err_path);
  close(fd);
  CommandResult r;
  const std::string cmd = std::string("timeout 60 ") + ARMEYE_CLI + " " + args + " 2>" + err_path;
  FILE* p = popen(cmd.c_str(), "r");
  std::array<char, 4096> buf;
  std::size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream e(err_path);
  std::stringstream ss;
  ss << e.rdbuf();
  r.err = ss.str();
  unlink(err_path);
  return r;
}

std::string WriteTempConfig(const std::string& extra_sim) {
  std::ifstream in(kSimYaml);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string y = ss.str();
  const auto at = y.find("simulation:");
  y = y.substr(0, at) + "simulation:\n  spawn_drives: true\n  drives:\n" + extra_sim;
  char path[] = "/tmp/armeye-bus-config-XXXXXX";
  const int fd = mkstemp(path);
  close(fd);
  std::ofstream(path) << y;
  return path;
}

class SimDrivesProcessFaults : public ::testing::Test {
 protected:
  void SetUp() override {
    config_ = LoadBusConfig(kSimYaml);
    SimDrivesProcess::Options o;
    o.armeye_path = ARMEYE_CLI;
    const Status s = SimDrivesProcess::Start(kSimYaml, o, &sim_);
    ASSERT_TRUE(s.ok()) << s.message();
    sim_->Apply(&config_);
    ASSERT_TRUE(CreateJointBus(config_, &joints_).ok());
    const Status open = joints_->Open();
    ASSERT_TRUE(open.ok()) << open.message();
    const Status en = joints_->Enable();
    ASSERT_TRUE(en.ok()) << en.message();
  }
  void TearDown() override {
    if (joints_) joints_->Close();
    joints_.reset();
    if (sim_) {
      EXPECT_TRUE(sim_->Stop().ok());
    }
  }

  /// Injects `command`, then runs the 250 Hz cycle toward a pose until a Read fails (at most
  /// 1 s); returns that status and checks the arm ends up stopped.
  Status InjectAndRun(const std::string& command) {
    std::string answer;
    const Status c = sim_->Command(command, &answer);
    EXPECT_TRUE(c.ok()) << c.message();
    EXPECT_EQ(answer.rfind("ok", 0), 0u) << answer;
    std::vector<JointState> st;
    const std::vector<double> goal = {0.3, -0.3, 0.4, 0.5, -0.5};
    const std::int64_t t0 = MonotonicNowNs();
    Status s;
    for (int i = 0; i < 250; ++i) {
      s = joints_->Read(&st);
      if (!s.ok()) break;
      const double u = std::min(double(MonotonicNowNs() - t0) * 1e-9 / 0.6, 1.0);
      std::vector<double> q(goal.size());
      for (std::size_t k = 0; k < q.size(); ++k) q[k] = goal[k] * u;
      joints_->Write(q);
      SleepMs(4);
    }
    // Safe stop: nothing stays enabled and nothing keeps moving.
    joints_->Disable();
    bool stopped = false;
    for (int i = 0; i < 50 && !stopped; ++i) {
      joints_->Read(&st);
      stopped = true;
      for (const JointState& j : st) stopped = stopped && !j.enabled;
      SleepMs(4);
    }
    EXPECT_TRUE(stopped) << "a joint is still enabled after the fault";
    std::string status;
    EXPECT_TRUE(sim_->Command("status", &status).ok());
    return s;
  }

  BusConfig config_;
  std::unique_ptr<SimDrivesProcess> sim_;
  std::unique_ptr<JointBus> joints_;
};

TEST_F(SimDrivesProcessFaults, MovesAllFiveJointsAcrossBothBuses) {
  std::vector<JointState> st;
  const std::vector<double> goal = {0.2, -0.1, 0.15, 0.3, -0.4};
  bool reached = false;
  for (int i = 0; i < 400 && !reached; ++i) {
    const Status s = joints_->Read(&st);
    ASSERT_TRUE(s.ok()) << s.message();
    ASSERT_TRUE(joints_->Write(goal).ok());
    reached = true;
    for (std::size_t k = 0; k < goal.size(); ++k) {
      reached = reached && std::abs(st[k].position_rad - goal[k]) < 1e-3 && st[k].enabled;
    }
    SleepMs(4);
  }
  EXPECT_TRUE(reached);
  EXPECT_TRUE(joints_->Disable().ok());
}

TEST_F(SimDrivesProcessFaults, SilentHeartbeatNamesTheCanJoint) {
  const Status s = InjectAndRun("fault silent_heartbeat shoulder");
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr("joint shoulder (CAN node 2): heartbeat lost")) << s.message();
}

TEST_F(SimDrivesProcessFaults, EmcyNamesTheJointAndTheError) {
  const Status s = InjectAndRun("fault emcy waist 0x4310");
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(),
              HasSubstr("joint waist (CAN node 1): EMCY 0x4310 excess temperature drive"))
      << s.message();
}

TEST_F(SimDrivesProcessFaults, DroppedFramesNameTheJoint) {
  const Status s = InjectAndRun("fault drop_frames elbow 1.0");
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr("joint elbow (CAN node 3): no TPDO for 10 SYNC cycles"))
      << s.message();
}

TEST_F(SimDrivesProcessFaults, ModbusTimeoutNamesTheServo) {
  const Status s = InjectAndRun("fault modbus_timeout wrist_roll");
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr("joint wrist_roll (Modbus unit 5): read registers failed"))
      << s.message();
}

TEST_F(SimDrivesProcessFaults, StuckEncoderNamesTheJoint) {
  const Status s = InjectAndRun("fault stuck_encoder wrist_pitch");
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr("joint wrist_pitch (Modbus unit 4): encoder stuck"))
      << s.message();
}

TEST_F(SimDrivesProcessFaults, EstopStopsTheWholeArm) {
  const Status s = InjectAndRun("fault estop");
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr("e-stop (discrete input 0) pressed")) << s.message();
}

TEST_F(SimDrivesProcessFaults, StopsTheChildAndRemovesItsSockets) {
  const pid_t pid = sim_->pid();
  const std::string control = sim_->control_socket();
  joints_->Close();
  joints_.reset();
  ASSERT_TRUE(sim_->Stop().ok());
  EXPECT_NE(kill(pid, 0), 0);  // reaped: no such process
  struct stat st;
  EXPECT_NE(stat(control.c_str(), &st), 0);
  sim_.reset();
}

TEST(SimDrivesProcessStart, ReportsAChildThatCannotStart) {
  std::unique_ptr<SimDrivesProcess> sim;
  SimDrivesProcess::Options o;
  o.armeye_path = ARMEYE_CLI;
  const Status s = SimDrivesProcess::Start("/nonexistent/sim.yaml", o, &sim);
  ASSERT_FALSE(s.ok());
  EXPECT_THAT(s.message(), HasSubstr("exited with status 1 before it was ready")) << s.message();
}

TEST(SimDrivesSignal, Sigusr1InjectsTheConfiguredSignalFaults) {
  const std::string cfg =
      WriteTempConfig("    faults: [{joint: elbow, type: emcy, code: 0x7305, on_signal: true}]\n");
  BusConfig config = LoadBusConfig(cfg);
  SimDrivesProcess::Options o;
  o.armeye_path = ARMEYE_CLI;
  std::unique_ptr<SimDrivesProcess> sim;
  ASSERT_TRUE(SimDrivesProcess::Start(cfg, o, &sim).ok());
  sim->Apply(&config);
  std::unique_ptr<JointBus> joints;
  ASSERT_TRUE(CreateJointBus(config, &joints).ok());
  ASSERT_TRUE(joints->Open().ok());
  std::vector<JointState> st;
  ASSERT_TRUE(joints->Read(&st).ok());
  ASSERT_EQ(kill(sim->pid(), SIGUSR1), 0);
  Status s;
  for (int i = 0; i < 100 && s.ok(); ++i) {
    s = joints->Read(&st);
    SleepMs(4);
  }
  EXPECT_THAT(s.message(),
              HasSubstr("joint elbow (CAN node 3): EMCY 0x7305 incremental sensor 1 fault"))
      << s.message();
  EXPECT_TRUE(st[2].fault);
  joints.reset();
  sim.reset();
  unlink(cfg.c_str());
}

TEST(JointsCli, MovesTheSimulatedArmItSpawnedAndPrintsJson) {
  const CommandResult r =
      RunCli("joints --config " + kSimYaml + " --move 0.1,-0.1,0.2,0.3,-0.3 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_TRUE(j["simulated"].get<bool>());
  ASSERT_EQ(j["joints"].size(), 5u);
  EXPECT_EQ(j["joints"][3]["name"], "wrist_pitch");
  EXPECT_LT(j["max_error_rad"].get<double>(), 1e-3);
  EXPECT_NEAR(j["joints"][4]["position_rad"].get<double>(), -0.3, 1e-3);
  EXPECT_FALSE(j["joints"][0]["enabled"].get<bool>());  // disabled after the move
}

TEST(JointsCli, AFaultFromTheConfigurationAbortsTheMoveNamingTheJoint) {
  const std::string cfg =
      WriteTempConfig("    faults: [{joint: elbow, type: emcy, after_s: 0.4}]\n");
  const CommandResult r = RunCli("joints --config " + cfg + " --move 1.0,1.0,1.0,1.0,1.0");
  unlink(cfg.c_str());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("joint elbow (CAN node 3): EMCY 0x2310"));
}

TEST(JointsCli, RejectsABadConfigurationOneLinePerKey) {
  const std::string cfg = WriteTempConfig("    noise_counts: -1\n");
  std::string y;
  {
    std::ifstream in(cfg);
    std::stringstream ss;
    ss << in.rdbuf();
    y = ss.str();
  }
  y.replace(y.find("node_id: 2"), 10, "node_id: 1");
  std::ofstream(cfg) << y;
  const CommandResult r = RunCli("joints --config " + cfg);
  unlink(cfg.c_str());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr(": joints[1].node_id: 1 is used twice on the CAN bus\n"));
  EXPECT_THAT(r.err, HasSubstr(": simulation.drives.noise_counts: must be >= 0\n"));
}

TEST(JointsCli, RejectsAMoveOutsideTheLimitsNamingTheJoint) {
  const CommandResult r = RunCli("joints --config " + kSimYaml + " --move 0,0,0,0,9");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("joint wrist_roll target 9 rad is outside joints[4]"));
}

}  // namespace
}  // namespace armeye
