#include "armeye/drivers/modbus_joints.hpp"

#include <gtest/gtest.h>

#include "armeye/drivers/joints_sim.hpp"
#include "joints_test_util.hpp"

namespace armeye {
namespace {

using testing::ArmYaml;
using testing::RunCycles;

class ModbusJoints : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    config_ = LoadBusConfigFromString(ArmYaml("", GetParam(), false, true));
    const Status s = SimDrives::Start(config_, {}, &sim_);
    ASSERT_TRUE(s.ok()) << s.message();
    config_.modbus->tcp = sim_->modbus_tcp();  // the port the server got
    joints_ = std::make_unique<ModbusJointBus>(*config_.modbus, config_.joints);
    const Status o = joints_->Open();
    ASSERT_TRUE(o.ok()) << o.message();
  }
  void TearDown() override {
    joints_.reset();
    sim_.reset();
  }

  Status MoveUntilFault(double a, double b, int max_cycles) {
    std::vector<JointState> st;
    return RunCycles(
        *joints_, max_cycles,
        [&](double t) {
          const double u = std::min(t / 0.5, 1.0);
          return std::vector<double>{a * u, b * u};
        },
        [](const std::vector<JointState>&, const Status& s) { return !s.ok(); }, &st);
  }

  void ExpectServosStopped(const std::string& except_joint = "") {
    bool stopped = false;
    for (int i = 0; i < 100 && !stopped; ++i) {
      testing::SleepMs(4);
      stopped = true;
      for (const SimAxisState& a : sim_->Axes()) {
        if (a.joint != except_joint) stopped = stopped && std::abs(a.velocity_counts_s) < 1.0;
      }
    }
    EXPECT_TRUE(stopped) << "a servo is still moving after the fault";
  }

  BusConfig config_;
  std::unique_ptr<SimDrives> sim_;
  std::unique_ptr<ModbusJointBus> joints_;
};

TEST_P(ModbusJoints, ReadsPositionsInTheConfiguredWordOrder) {
  std::vector<JointState> st;
  ASSERT_TRUE(joints_->Read(&st).ok());
  ASSERT_EQ(st.size(), 2u);
  EXPECT_NEAR(st[0].position_rad, 0.0, 1e-4);
  EXPECT_NEAR(st[1].position_rad, 0.0, 1e-4);  // starts at its zero offset of -500 counts
}

TEST_P(ModbusJoints, EnablesMovesAndDisables) {
  const Status e = joints_->Enable();
  ASSERT_TRUE(e.ok()) << e.message();
  std::vector<JointState> st;
  const Status s = RunCycles(
      *joints_, 400,
      [](double) {
        return std::vector<double>{-0.5, 1.2};
      },
      [](const std::vector<JointState>& x, const Status& r) {
        return !r.ok() || (std::abs(x[0].position_rad + 0.5) < 2e-4 &&
                           std::abs(x[1].position_rad - 1.2) < 2e-4 && x[1].velocity_rad_s == 0);
      },
      &st);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_NEAR(st[0].position_rad, -0.5, 2e-4);
  EXPECT_NEAR(st[1].position_rad, 1.2, 2e-4);
  EXPECT_TRUE(st[0].enabled);
  ASSERT_TRUE(joints_->Disable().ok());
  ASSERT_TRUE(joints_->Read(&st).ok());
  EXPECT_FALSE(st[0].enabled);
  EXPECT_FALSE(st[1].enabled);
}

TEST_P(ModbusJoints, TimeoutIsReportedAfterBoundedRetriesWithoutBlockingTheCycle) {
  ASSERT_TRUE(joints_->Enable().ok());
  ASSERT_TRUE(sim_->InjectFault({"j5", SimFault::Type::kModbusTimeout}).ok());
  const std::int64_t t0 = MonotonicNowNs();
  std::vector<JointState> st;
  const Status s = joints_->Read(&st);
  const double took_ms = double(MonotonicNowNs() - t0) * 1e-6;
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find(
                "joint j5 (Modbus unit 5): read registers failed after 2 attempts (timeout 50 ms)"),
            std::string::npos)
      << s.message();
  EXPECT_EQ(s.message().find("joint j4"), std::string::npos) << s.message();
  EXPECT_FALSE(st[0].fault);
  EXPECT_TRUE(st[1].fault);
  // 2 attempts x 50 ms for j5, plus the healthy requests and the stop commands.
  EXPECT_LT(took_ms, 250.0);
  EXPECT_FALSE(joints_->Write({0.1, 0.1}).ok());
  ExpectServosStopped("j5");
}

TEST_P(ModbusJoints, ASilentServoIsNotAskedAgainInTheSameCycle) {
  ASSERT_TRUE(joints_->Enable().ok());
  ASSERT_TRUE(sim_->InjectFault({"j5", SimFault::Type::kModbusTimeout}).ok());
  const std::int64_t t0 = MonotonicNowNs();
  std::vector<JointState> st;
  ASSERT_FALSE(joints_->Read(&st).ok());
  EXPECT_FALSE(joints_->Write({0.1, 0.1}).ok());
  const Status d = joints_->Disable();  // the control loop's safe stop after the fault
  const double took_ms = double(MonotonicNowNs() - t0) * 1e-6;
  // One timeout budget (2 attempts x 50 ms) for the cycle; asking j5 again in the safe stop
  // would cost another 100 ms.
  EXPECT_LT(took_ms, 180.0);
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.message().find("joint j5 (Modbus unit 5): read registers not sent: unit 5 silent"),
            std::string::npos)
      << d.message();
  // The next cycle asks it again.
  const std::int64_t t1 = MonotonicNowNs();
  ASSERT_FALSE(joints_->Read(&st).ok());
  EXPECT_GE(double(MonotonicNowNs() - t1) * 1e-6, 95.0);
}

TEST_P(ModbusJoints, GarbageRepliesAreReportedAfterTheRetriesNamingTheServo) {
  ASSERT_TRUE(joints_->Enable().ok());
  SimFault f{"j5", SimFault::Type::kCorruptFrames};
  f.rate = 1.0;
  ASSERT_TRUE(sim_->InjectFault(f).ok());
  std::vector<JointState> st;
  const Status s = joints_->Read(&st);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("joint j5 (Modbus unit 5): read registers failed after 2 attempts "
                             "(timeout 50 ms): Invalid data"),
            std::string::npos)
      << s.message();
  EXPECT_FALSE(st[0].fault);  // j4 answers (and holds the e-stop input: it is read)
  EXPECT_TRUE(st[1].fault);
  ExpectServosStopped("j5");
  // Cleared: the servo answers properly again and the joints come back.
  sim_->ClearFaults();
  ASSERT_TRUE(joints_->ResetFaults().ok());
  const Status e = joints_->Enable();
  ASSERT_TRUE(e.ok()) << e.message();
}

TEST_P(ModbusJoints, ServoFaultIsReportedWithItsCodeAndReset) {
  ASSERT_TRUE(joints_->Enable().ok());
  SimFault f{"j4", SimFault::Type::kEmcy};
  f.code = 0x0042;
  ASSERT_TRUE(sim_->InjectFault(f).ok());
  const Status s = MoveUntilFault(0.3, 0.3, 50);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("joint j4 (Modbus unit 4): servo fault"), std::string::npos)
      << s.message();
  EXPECT_NE(s.message().find("fault code 0x0042"), std::string::npos) << s.message();
  ExpectServosStopped();
  ASSERT_TRUE(joints_->ResetFaults().ok());
  const Status e = joints_->Enable();
  ASSERT_TRUE(e.ok()) << e.message();
}

TEST_P(ModbusJoints, EstopDiscreteInputStopsEveryServo) {
  ASSERT_TRUE(joints_->Enable().ok());
  ASSERT_TRUE(sim_->InjectFault({"", SimFault::Type::kEstop}).ok());
  const Status s = MoveUntilFault(0.3, 0.3, 50);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("joint j4 (Modbus unit 4): e-stop (discrete input 2) pressed"),
            std::string::npos)
      << s.message();
  EXPECT_NE(s.message().find("joint j5"), std::string::npos) << s.message();
  ExpectServosStopped();
  sim_->ClearFaults();
  ASSERT_TRUE(joints_->ResetFaults().ok());
}

TEST_P(ModbusJoints, StuckEncoderIsReportedWhileMoving) {
  ASSERT_TRUE(joints_->Enable().ok());
  ASSERT_TRUE(sim_->InjectFault({"j4", SimFault::Type::kStuckEncoder}).ok());
  const Status s = MoveUntilFault(1.0, 0.0, 250);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("joint j4 (Modbus unit 4): encoder stuck"), std::string::npos)
      << s.message();
}

TEST_P(ModbusJoints, StuckEncoderIsReportedDuringAScanSizedMoveOfFiveMilliradians) {
  ASSERT_TRUE(joints_->Enable().ok());
  ASSERT_TRUE(sim_->InjectFault({"j4", SimFault::Type::kStuckEncoder}).ok());
  const Status s = MoveUntilFault(0.005, 0.0, 250);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("joint j4 (Modbus unit 4): encoder stuck"), std::string::npos)
      << s.message();
}

TEST_P(ModbusJoints, ReportsAVanishedServerAsAFaultWithoutBlocking) {
  std::vector<JointState> st;
  ASSERT_TRUE(joints_->Read(&st).ok());
  sim_.reset();
  const std::int64_t t0 = MonotonicNowNs();
  const Status s = joints_->Read(&st);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("joint j4 (Modbus unit 4)"), std::string::npos) << s.message();
  EXPECT_LT(MonotonicNowNs() - t0, 250'000'000);
}

INSTANTIATE_TEST_SUITE_P(WordOrders, ModbusJoints, ::testing::Values("big", "little"));

TEST(ModbusJointsWordOrder, AMismatchedWordOrderReadsAnotherPosition) {
  BusConfig c = LoadBusConfigFromString(ArmYaml("", "big", false, true));
  std::unique_ptr<SimDrives> sim;
  ASSERT_TRUE(SimDrives::Start(c, {}, &sim).ok());
  ModbusConfig wrong = *c.modbus;
  wrong.tcp = sim->modbus_tcp();
  wrong.registers.word_order = modbus::WordOrder::kLittle;
  ModbusJointBus joints(wrong, c.joints);
  ASSERT_TRUE(joints.Open().ok());
  std::vector<JointState> st;
  ASSERT_TRUE(joints.Read(&st).ok());
  // j5 sits at -500 +- 2 counts = registers {0xFFFF, 0xFE0C}; read low word first that is about
  // 0xFE0CFFFF = -32702465 counts = -411 rad instead of 0.
  EXPECT_NEAR(st[1].position_rad, c.joints[1].ToRad(static_cast<std::int32_t>(0xFE0CFFFFu)), 3.0);
  EXPECT_LT(st[1].position_rad, -400.0);
}

TEST(ModbusJointsOpen, ReportsAnUnreachableServerNamingTheEndpoint) {
  BusConfig c = LoadBusConfigFromString(ArmYaml("", "big", false, true));
  c.modbus->tcp = "127.0.0.1:1";  // nothing listens on port 1
  ModbusJointBus joints(*c.modbus, c.joints);
  const Status s = joints.Open();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("127.0.0.1:1"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace armeye
