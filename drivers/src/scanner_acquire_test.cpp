#include <unistd.h>

#include <filesystem>

#include <gtest/gtest.h>

#include "arm_test_rig.hpp"
#include "armeye/drivers/arm_ideal_bus.hpp"
#include "armeye/drivers/scanner.hpp"
#include "armeye/io/scan_io.hpp"

namespace armeye {
namespace {

namespace fs = std::filesystem;
using testing::FakeCamera;

fs::path TempDir(const std::string& name) {
  const fs::path p =
      fs::temp_directory_path() / ("armeye_scanner_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  return p;
}

std::vector<JointLimits> LimitsOf(const KinematicChain& c) {
  std::vector<JointLimits> l;
  for (const DhJoint& j : c.joints()) l.push_back(j.limits);
  return l;
}

struct ScanRig : ::testing::Test {
  void SetUp() override {
    bus = std::make_unique<IdealJointBus>(chain.names(), LimitsOf(chain),
                                          testing::LevelCameraJoints());
    ASSERT_TRUE(bus->Open());
    ASSERT_TRUE(bus->Enable());
    ControlOptions co;
    co.settle.cycles = 10;
    control = std::make_unique<ControlLoop>(bus.get(), LimitsOf(chain), co);
    ASSERT_TRUE(control->Start());
    ASSERT_TRUE(camera.Open());
    reference = chain.Forward(testing::LevelCameraJoints());
  }
  void TearDown() override {
    control->Stop();
    for (const fs::path& d : dirs) fs::remove_all(d);
  }
  fs::path Dir(const std::string& name) {
    dirs.push_back(TempDir(name));
    return dirs.back();
  }
  ScanPlan Line(int poses) {
    LineScanOptions o;
    o.poses = poses;
    return PlanLineScan(reference, o);
  }

  KinematicChain chain = testing::FiveAxisArm();
  std::unique_ptr<IdealJointBus> bus;
  std::unique_ptr<ControlLoop> control;
  FakeCamera camera;
  Eigen::Isometry3d reference;
  ScannerOptions options;
  std::vector<fs::path> dirs;
};

TEST(PlanLineScan, PlacesTheThesisLineOfSeventeenPosesCentredOnTheReference) {
  const Eigen::Isometry3d ref = LookAt({0.35, 0.05, 0.3}, {1.0, 0.2, 0.25});
  const ScanPlan plan = PlanLineScan(ref, LineScanOptions{});
  ASSERT_EQ(plan.T_base_camera.size(), 17u);
  EXPECT_EQ(plan.reference, 8);
  EXPECT_LT((plan.T_base_camera[8].translation() - ref.translation()).norm(), 1e-12);
  for (std::size_t i = 1; i < 17; ++i) {
    const Eigen::Vector3d step =
        plan.T_base_camera[i].translation() - plan.T_base_camera[i - 1].translation();
    EXPECT_NEAR(step.norm(), 0.01, 1e-12);
    EXPECT_NEAR(step.z(), 0.0, 1e-12);                                   // horizontal
    EXPECT_GT(step.dot(ref.linear().col(0)), 0.0);                       // toward image right
    EXPECT_TRUE(plan.T_base_camera[i].linear().isApprox(ref.linear()));  // same orientation
  }
  LineScanOptions o;
  o.direction_base = Eigen::Vector3d(0, 0, 1);
  EXPECT_THROW(PlanLineScan(ref, o), std::invalid_argument);
  o.direction_base = Eigen::Vector3d(1, 0, 0.5);
  o.poses = 3;
  o.reference = 0;
  const ScanPlan p2 = PlanLineScan(ref, o);
  EXPECT_NEAR(p2.T_base_camera[2].translation().x() - ref.translation().x(), 0.02, 1e-12);
}

TEST(LookAt, BuildsAnUprightCameraLookingAtTheTarget) {
  const Eigen::Isometry3d T = LookAt({0, 0, 0.3}, {1, 0, 0.3});
  EXPECT_TRUE(T.linear().col(2).isApprox(Eigen::Vector3d(1, 0, 0)));   // forward
  EXPECT_TRUE(T.linear().col(1).isApprox(Eigen::Vector3d(0, 0, -1)));  // image down = base down
  EXPECT_TRUE(T.linear().col(0).isApprox(Eigen::Vector3d(0, -1, 0)));  // image right
  EXPECT_THROW(LookAt({0, 0, 0}, {0, 0, 1}), std::invalid_argument);
}

TEST_F(ScanRig, WritesEveryFrameWithEncoderPosesJointsAndStamps) {
  Scanner scanner(chain, *control, camera, options);
  camera.with_truth = true;
  std::vector<std::string> events;
  const fs::path dir = Dir("ok");
  const ScanResult r = scanner.Acquire(Line(5), dir, nullptr, [&](const ScanProgress& p) {
    events.push_back(ScanEventName(p.event));
  });
  ASSERT_TRUE(r.status) << r.status.message();
  EXPECT_EQ(r.frames_written, 5);
  EXPECT_EQ(events.front(), "planned");
  EXPECT_EQ(events.back(), "done");
  const Scan s = ReadScan(dir);
  ASSERT_EQ(s.frames.size(), 5u);
  EXPECT_EQ(s.reference, 2);
  EXPECT_TRUE(s.incomplete_reason.empty());
  EXPECT_FALSE(s.gt.labels.empty());  // the reference view's truth
  for (std::size_t i = 0; i < 5; ++i) {
    const ScanFrame& f = s.frames[i];
    ASSERT_TRUE(f.joints_rad.has_value());
    ASSERT_TRUE(f.stamp_ns.has_value());
    EXPECT_FALSE(f.gt_depth_m.empty());
    // The pose written is FK of the joints written, and the planned pose within the settle
    // tolerance.
    EXPECT_LT((chain.Forward(*f.joints_rad).translation() - f.T_base_camera.translation()).norm(),
              1e-5);
    EXPECT_LT(
        (f.T_base_camera.translation() - r.frames[i].T_base_camera_planned.translation()).norm(),
        0.5e-3);
    EXPECT_LE(std::abs(r.frames[i].encoder_offset_ns), 20000000);
    if (i > 0) {
      const double step_mm =
          (f.T_base_camera.translation() - s.frames[i - 1].T_base_camera.translation()).norm() *
          1e3;
      EXPECT_NEAR(step_mm, 10.0, 0.5);
      EXPECT_GT(*f.stamp_ns, *s.frames[i - 1].stamp_ns);
    }
  }
  EXPECT_GT(r.timing.cycles, 0);
}

TEST_F(ScanRig, DriveFaultAbortsWithTheReasonAndKeepsTheFramesTaken) {
  Scanner scanner(chain, *control, camera, options);
  const fs::path dir = Dir("fault");
  const ScanResult r = scanner.Acquire(Line(5), dir, nullptr, [&](const ScanProgress& p) {
    if (p.event == ScanProgress::Event::kMoving && p.pose == 2)
      bus->InjectFault(1, "EMCY 0x7500 communication");
  });
  ASSERT_FALSE(r.status);
  EXPECT_NE(r.status.message().find("pose 3/5"), std::string::npos) << r.status.message();
  EXPECT_NE(r.status.message().find("EMCY 0x7500"), std::string::npos) << r.status.message();
  EXPECT_EQ(r.frames_written, 2);
  const Scan s = ReadScan(dir);
  EXPECT_EQ(s.frames.size(), 2u);
  EXPECT_NE(s.incomplete_reason.find("EMCY 0x7500"), std::string::npos);
}

TEST_F(ScanRig, MissingFrameAbortsAndKeepsTheFramesTaken) {
  Scanner scanner(chain, *control, camera, options);
  camera.fail_after = 3;
  const fs::path dir = Dir("noframe");
  const ScanResult r = scanner.Acquire(Line(5), dir);
  ASSERT_FALSE(r.status);
  EXPECT_NE(r.status.message().find("pose 4/5: capture: fake camera: no frame within"),
            std::string::npos)
      << r.status.message();
  const Scan s = ReadScan(dir);
  EXPECT_EQ(s.frames.size(), 3u);
  EXPECT_FALSE(s.incomplete_reason.empty());
}

TEST_F(ScanRig, SettleTimeoutAbortsAndKeepsTheFramesTaken) {
  options.settle_timeout_s = 0.4;
  ScanPlan plan = Line(3);
  // The last pose is 25 cm away: its move takes longer than the settle timeout.
  plan.T_base_camera[2].translation().z() -= 0.25;
  plan.reference = 1;
  const fs::path dir = Dir("timeout");
  options.max_joint_step_rad = 3.0;
  Scanner lenient(chain, *control, camera, options);
  const ScanResult r = lenient.Acquire(plan, dir);
  ASSERT_FALSE(r.status);
  EXPECT_NE(r.status.message().find("did not settle within 0.4 s"), std::string::npos)
      << r.status.message();
  EXPECT_EQ(ReadScan(dir).frames.size(), 2u);
}

TEST_F(ScanRig, UnreachablePlanIsRefusedBeforeTheArmMoves) {
  Scanner scanner(chain, *control, camera, options);
  ScanPlan plan = Line(3);
  plan.T_base_camera[2].translation().x() += 2.0;
  const std::vector<double> before = bus->TruePositions();
  const fs::path dir = Dir("unreachable");
  const ScanResult r = scanner.Acquire(plan, dir);
  ASSERT_FALSE(r.status);
  EXPECT_NE(r.status.message().find("pose 3/3"), std::string::npos) << r.status.message();
  EXPECT_NE(r.status.message().find("unreachable"), std::string::npos) << r.status.message();
  EXPECT_EQ(bus->TruePositions(), before);
  EXPECT_EQ(r.frames_written, 0);
  EXPECT_FALSE(fs::exists(dir / "scan.yaml"));
}

TEST_F(ScanRig, CancelStopsAfterTheCurrentFrame) {
  Scanner scanner(chain, *control, camera, options);
  std::atomic<bool> cancel{false};
  const fs::path dir = Dir("cancel");
  const ScanResult r = scanner.Acquire(Line(5), dir, &cancel, [&](const ScanProgress& p) {
    if (p.event == ScanProgress::Event::kCaptured && p.pose == 1) cancel = true;
  });
  ASSERT_FALSE(r.status);
  EXPECT_NE(r.status.message().find("cancelled"), std::string::npos);
  EXPECT_EQ(ReadScan(dir).frames.size(), 2u);
}

TEST_F(ScanRig, FrameWithoutEncoderReadingsNearItsStampIsRefused) {
  camera.stamp_offset_ns = 2000000000LL;  // camera clock 2 s ahead of the encoders
  options.capture_timeout_s = 0.3;
  Scanner scanner(chain, *control, camera, options);
  const ScanResult r = scanner.Acquire(Line(3), Dir("stamps"));
  ASSERT_FALSE(r.status);
  EXPECT_NE(r.status.message().find("nearest encoder reading"), std::string::npos)
      << r.status.message();
}

}  // namespace
}  // namespace armeye
