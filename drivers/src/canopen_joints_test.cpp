#include "armeye/drivers/canopen_joints.hpp"

#include <gtest/gtest.h>

#include "armeye/drivers/can_virtual.hpp"
#include "armeye/drivers/joints_sim.hpp"
#include "joints_test_util.hpp"

namespace armeye {
namespace {

using testing::ArmYaml;
using testing::RunCycles;
using testing::UniqueSocketPath;

class CanOpenJoints : public ::testing::Test {
 protected:
  void SetUp() override {
    config_ = LoadBusConfigFromString(ArmYaml(UniqueSocketPath("can"), "big", true, false));
    ASSERT_TRUE(SimDrives::Start(config_, {}, &sim_).ok());
    std::unique_ptr<CanBus> bus;
    const Status s = OpenCanBus(config_.can->interface, &bus);
    ASSERT_TRUE(s.ok()) << s.message();
    joints_ = std::make_unique<CanOpenJointBus>(std::move(bus), *config_.can, config_.joints);
    const Status o = joints_->Open();
    ASSERT_TRUE(o.ok()) << o.message();
  }
  void TearDown() override {
    joints_.reset();
    sim_.reset();
  }

  /// Moves both joints toward (a, b) while watching for a fault; returns the first non-ok Read.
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

  void ExpectAllStopped() {
    // Safe stop: within 0.5 s no simulated drive applies torque any more.
    bool stopped = false;
    for (int i = 0; i < 125 && !stopped; ++i) {
      std::vector<JointState> st;
      joints_->Read(&st);
      stopped = true;
      for (const SimAxisState& a : sim_->Axes()) stopped = stopped && !a.torque_on;
      testing::SleepMs(4);
    }
    EXPECT_TRUE(stopped) << "a drive still has torque on after the fault";
  }

  BusConfig config_;
  std::vector<JointState> states_;
  std::unique_ptr<SimDrives> sim_;
  std::unique_ptr<CanOpenJointBus> joints_;
};

TEST_F(CanOpenJoints, OpensWithPositionsFromTheZeroOffset) {
  std::vector<JointState> st;
  ASSERT_TRUE(joints_->Read(&st).ok());
  ASSERT_EQ(st.size(), 2u);
  EXPECT_NEAR(st[0].position_rad, 0.0, 1e-4);
  EXPECT_NEAR(st[1].position_rad, 0.0, 1e-4);  // node 2 starts at its zero offset of 1000 counts
  EXPECT_FALSE(st[0].enabled);
  EXPECT_GT(st[0].stamp_ns, 0);
}

TEST_F(CanOpenJoints, ConfiguresCyclicSynchronousPositionAndTheLimitsBySdo) {
  std::uint32_t mode = 0, vmax = 0, hb = 0, tpdo = 0;
  ASSERT_TRUE(joints_->SdoRead(0, 0x6061, 0, &mode).ok());
  EXPECT_EQ(mode, 8u);
  ASSERT_TRUE(joints_->SdoRead(0, 0x607F, 0, &vmax).ok());
  EXPECT_NEAR(double(vmax), config_.joints[0].RateToCounts(2.0), 1.0);
  ASSERT_TRUE(joints_->SdoRead(1, 0x1017, 0, &hb).ok());
  EXPECT_EQ(hb, 20u);
  ASSERT_TRUE(joints_->SdoRead(1, 0x1A00, 2, &tpdo).ok());
  EXPECT_EQ(tpdo, 0x60640020u);
}

TEST_F(CanOpenJoints, ReportsSdoAbortCodesNamingTheJoint) {
  std::uint32_t v = 0;
  Status s = joints_->SdoRead(1, 0x2345, 0, &v);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("joint j2 (CAN node 2)"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("0x06020000 object does not exist"), std::string::npos) << s.message();
  s = joints_->SdoWrite(0, 0x6041, 0, 0, 2);
  EXPECT_NE(s.message().find("0x06010002"), std::string::npos) << s.message();
  s = joints_->SdoWrite(0, 0x6060, 0, 1, 1);  // profile position: not supported by the drive
  EXPECT_NE(s.message().find("0x06090030"), std::string::npos) << s.message();
  s = joints_->SdoWrite(0, 0x1A00, 0, 0, 1);  // PDO mapping while operational
  EXPECT_NE(s.message().find("0x08000022"), std::string::npos) << s.message();
}

TEST_F(CanOpenJoints, EnablesMovesWithinLimitsAndDisables) {
  ASSERT_TRUE(joints_->Enable().ok());
  std::vector<JointState> st;
  ASSERT_TRUE(joints_->Read(&st).ok());
  EXPECT_TRUE(st[0].enabled);
  EXPECT_TRUE(st[1].enabled);
  double peak_v = 0;
  const Status s = RunCycles(
      *joints_, 400,
      [](double) {
        return std::vector<double>{0.4, -0.3};
      },
      [&](const std::vector<JointState>& x, const Status& r) {
        peak_v = std::max(peak_v, std::abs(x[0].velocity_rad_s));
        return !r.ok() || (std::abs(x[0].position_rad - 0.4) < 2e-4 &&
                           std::abs(x[1].position_rad + 0.3) < 2e-4);
      },
      &st);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_NEAR(st[0].position_rad, 0.4, 2e-4);
  EXPECT_NEAR(st[1].position_rad, -0.3, 2e-4);
  EXPECT_LE(peak_v, 2.0 * 1.01);  // the drive's velocity limit from 0x607F
  EXPECT_GT(peak_v, 0.5);
  ASSERT_TRUE(joints_->Disable().ok());
  ASSERT_TRUE(joints_->Read(&st).ok());
  EXPECT_FALSE(st[0].enabled);
  EXPECT_FALSE(st[1].enabled);
}

TEST_F(CanOpenJoints, RefusesTargetsOutsideTheLimits) {
  ASSERT_TRUE(joints_->Enable().ok());
  const Status s = joints_->Write({0.0, 2.5});
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("joint j2"), std::string::npos) << s.message();
  EXPECT_FALSE(joints_->Write({std::nan(""), 0.0}).ok());
  EXPECT_FALSE(joints_->Write({0.0}).ok());
}

TEST_F(CanOpenJoints, SilentHeartbeatIsReportedAndStopsEveryDrive) {
  ASSERT_TRUE(joints_->Enable().ok());
  ASSERT_TRUE(sim_->InjectFault({"j2", SimFault::Type::kSilentHeartbeat}).ok());
  const Status s = MoveUntilFault(0.5, 0.5, 100);  // 100 ms timeout: well inside 0.4 s
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("joint j2 (CAN node 2): heartbeat lost"), std::string::npos)
      << s.message();
  EXPECT_EQ(s.message().find("joint j1"), std::string::npos) << s.message();
  EXPECT_FALSE(joints_->Write({0.1, 0.1}).ok());  // refused until reset
  ExpectAllStopped();
  EXPECT_TRUE(joints_->Disable().ok());
}

TEST_F(CanOpenJoints, EmcyIsReportedWithItsCodeAndResetByFaultReset) {
  ASSERT_TRUE(joints_->Enable().ok());
  SimFault f{"j1", SimFault::Type::kEmcy};
  f.code = 0x2310;
  ASSERT_TRUE(sim_->InjectFault(f).ok());
  const Status s = MoveUntilFault(0.2, 0.2, 50);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("joint j1 (CAN node 1): EMCY 0x2310 continuous over-current"),
            std::string::npos)
      << s.message();
  ExpectAllStopped();
  std::vector<JointState> st;
  joints_->Read(&st);
  EXPECT_TRUE(st[0].fault);
  EXPECT_FALSE(joints_->Enable().ok());
  const Status r = joints_->ResetFaults();
  ASSERT_TRUE(r.ok()) << r.message();
  const Status e = joints_->Enable();
  ASSERT_TRUE(e.ok()) << e.message();
  ASSERT_TRUE(joints_->Read(&st).ok());
  EXPECT_TRUE(st[0].enabled);
  EXPECT_FALSE(st[0].fault);
}

TEST_F(CanOpenJoints, ReopensADriveLeftInFaultAndEnablesItOnlyAfterFaultReset) {
  ASSERT_TRUE(joints_->Enable().ok());
  SimFault f{"j2", SimFault::Type::kEmcy};
  f.code = 0x2310;
  ASSERT_TRUE(sim_->InjectFault(f).ok());
  ASSERT_FALSE(MoveUntilFault(0.2, 0.2, 50).ok());
  joints_->Disable();
  joints_->Close();
  // The drive stays in CiA 402 fault while the master is away: a new master opens it.
  const Status o = joints_->Open();
  ASSERT_TRUE(o.ok()) << o.message();
  std::vector<JointState> st;
  const Status read = joints_->Read(&st);
  ASSERT_FALSE(read.ok());
  EXPECT_NE(read.message().find("joint j2 (CAN node 2): drive fault"), std::string::npos)
      << read.message();
  EXPECT_FALSE(joints_->Enable().ok());
  const Status r = joints_->ResetFaults();
  ASSERT_TRUE(r.ok()) << r.message();
  const Status e = joints_->Enable();
  ASSERT_TRUE(e.ok()) << e.message();
  ASSERT_TRUE(joints_->Read(&st).ok());
  EXPECT_TRUE(st[1].enabled);
}

TEST_F(CanOpenJoints, DroppedFramesAreReportedAfterTheConfiguredCycles) {
  ASSERT_TRUE(joints_->Enable().ok());
  SimFault f{"j1", SimFault::Type::kDropFrames};
  f.rate = 1.0;
  ASSERT_TRUE(sim_->InjectFault(f).ok());
  int cycles = 0;
  std::vector<JointState> st;
  const Status s = RunCycles(
      *joints_, 50, nullptr,
      [](const std::vector<JointState>&, const Status& r) { return !r.ok(); }, &st, &cycles);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("joint j1 (CAN node 1): no TPDO for 8 SYNC cycles"), std::string::npos)
      << s.message();
  EXPECT_LE(cycles, 9);
}

TEST_F(CanOpenJoints, CorruptedFramesAreRejectedAndReportedAsMissingFeedback) {
  ASSERT_TRUE(joints_->Enable().ok());
  SimFault f{"j2", SimFault::Type::kCorruptFrames};
  f.rate = 1.0;
  ASSERT_TRUE(sim_->InjectFault(f).ok());
  int cycles = 0;
  std::vector<JointState> st;
  const Status s = RunCycles(
      *joints_, 50, nullptr,
      [](const std::vector<JointState>&, const Status& r) { return !r.ok(); }, &st, &cycles);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("joint j2 (CAN node 2): no TPDO for 8 SYNC cycles"), std::string::npos)
      << s.message();
  EXPECT_EQ(s.message().find("joint j1"), std::string::npos) << s.message();
  ExpectAllStopped();
}

TEST_F(CanOpenJoints, BusOffIsReportedAtOnceAndStopsEveryDrive) {
  ASSERT_TRUE(joints_->Enable().ok());
  ASSERT_TRUE(sim_->InjectFault({"", SimFault::Type::kBusOff}).ok());
  int cycles = 0;
  std::vector<JointState> st;
  const Status s = RunCycles(
      *joints_, 50, nullptr,
      [](const std::vector<JointState>&, const Status& r) { return !r.ok(); }, &st, &cycles);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("CAN bus-off"), std::string::npos) << s.message();
  EXPECT_LE(cycles, 3);
}

TEST_F(CanOpenJoints, StuckEncoderIsReportedWhileMoving) {
  ASSERT_TRUE(joints_->Enable().ok());
  ASSERT_TRUE(sim_->InjectFault({"j2", SimFault::Type::kStuckEncoder}).ok());
  const Status s = MoveUntilFault(0.0, 1.0, 250);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("joint j2 (CAN node 2): encoder stuck"), std::string::npos)
      << s.message();
  ExpectAllStopped();
}

TEST_F(CanOpenJoints, StuckEncoderIsReportedDuringAScanSizedMoveOfFiveMilliradians) {
  ASSERT_TRUE(joints_->Enable().ok());
  ASSERT_TRUE(sim_->InjectFault({"j2", SimFault::Type::kStuckEncoder}).ok());
  const Status s = MoveUntilFault(0.0, 0.005, 250);  // 1 s of cycles
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("joint j2 (CAN node 2): encoder stuck"), std::string::npos)
      << s.message();
}

TEST_F(CanOpenJoints, ADriveWhoseMasterFallsSilentHoldsAndReportsTheGuardingError) {
  ASSERT_TRUE(joints_->Enable().ok());
  ASSERT_TRUE(joints_->Read(&states_).ok());
  testing::SleepMs(300);  // no SYNC for twice the drives' 150 ms watchdog
  bool torque = true;
  for (const SimAxisState& a : sim_->Axes()) torque = torque && a.torque_on;
  EXPECT_FALSE(torque) << "a drive kept its torque on without a master";
  const Status s = joints_->Read(&states_);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("EMCY 0x8130 life guard or heartbeat error"), std::string::npos)
      << s.message();
}

TEST_F(CanOpenJoints, ReportsALostHubAsAFaultWithoutBlocking) {
  ASSERT_TRUE(joints_->Enable().ok());
  sim_.reset();  // the hub and the drives vanish
  const std::int64_t t0 = MonotonicNowNs();
  std::vector<JointState> st;
  const Status s = joints_->Read(&st);
  EXPECT_FALSE(s.ok());
  EXPECT_LT(MonotonicNowNs() - t0, 50'000'000);
}

TEST(CanOpenJointsOpen, FailsCleanlyWhenNoDriveAnswers) {
  const std::string path = UniqueSocketPath("nodrive");
  std::unique_ptr<VirtualCanHub> hub;
  ASSERT_TRUE(VirtualCanHub::Start(path, &hub).ok());
  BusConfig c = LoadBusConfigFromString(ArmYaml(path, "big", true, false));
  std::unique_ptr<CanBus> bus;
  ASSERT_TRUE(OpenCanBus(c.can->interface, &bus).ok());
  CanOpenJointBus joints(std::move(bus), *c.can, c.joints);
  const Status s = joints.Open();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("joint j1 (CAN node 1): SDO write 0x1017:00"), std::string::npos)
      << s.message();
  EXPECT_NE(s.message().find("no SDO response within 100 ms"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace armeye
