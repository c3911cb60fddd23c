#include <atomic>
#include <cmath>
#include <thread>

#include <gtest/gtest.h>

#include "armeye/drivers/arm_clock.hpp"
#include "armeye/drivers/arm_control.hpp"
#include "armeye/drivers/arm_ideal_bus.hpp"

namespace armeye {
namespace {

std::vector<JointLimits> TwoJoints() {
  JointLimits a;
  a.min_position = -1.0;
  a.max_position = 1.0;
  a.max_velocity = 2.0;
  a.max_acceleration = 8.0;
  JointLimits b = a;
  b.max_velocity = 1.0;
  b.max_acceleration = 4.0;
  return {a, b};
}

TEST(JointLimiter, EnforcesPositionAndVelocityLimitsOnEveryCommand) {
  const double dt = 0.004;
  JointLimiter lim(TwoJoints(), dt);
  lim.Reset({0.0, 0.0});
  std::vector<double> prev = {0.0, 0.0};
  for (int k = 0; k < 400; ++k) {
    const std::vector<double>& q = lim.Limit({5.0, -5.0});  // far outside the limits
    EXPECT_LE(std::abs(q[0] - prev[0]), 2.0 * dt + 1e-12);
    EXPECT_LE(std::abs(q[1] - prev[1]), 1.0 * dt + 1e-12);
    EXPECT_LE(q[0], 1.0);
    EXPECT_GE(q[1], -1.0);
    EXPECT_TRUE(lim.limited());
    prev = q;
  }
  EXPECT_DOUBLE_EQ(prev[0], 1.0);
  EXPECT_DOUBLE_EQ(prev[1], -1.0);
  lim.Limit({1.0, std::nan("")});  // a NaN request holds the joint
  EXPECT_DOUBLE_EQ(lim.last()[1], -1.0);
  lim.Limit({1.0, -1.0});
  EXPECT_FALSE(lim.limited());
}

TEST(JointTrajectory, StaysWithinLimitsAndArrivesTogether) {
  const auto limits = TwoJoints();
  for (double dist : {0.01, 0.8}) {  // triangular and trapezoidal profiles
    const JointTrajectory traj({0.0, 0.0}, {dist, -dist}, limits);
    ASSERT_GT(traj.duration_s(), 0.0);
    std::vector<double> v, v_prev = {0.0, 0.0};
    const double h = 1e-4;
    for (double t = 0.0; t <= traj.duration_s(); t += h) {
      traj.Sample(t, &v);
      for (int i = 0; i < 2; ++i) {
        EXPECT_LE(std::abs(v[i]), limits[i].max_velocity + 1e-9);
        EXPECT_LE(std::abs(v[i] - v_prev[i]) / h, limits[i].max_acceleration * 1.001 + 1e-6);
      }
      v_prev = v;
    }
    const std::vector<double> end = traj.Sample(traj.duration_s() + 1.0, &v);
    EXPECT_DOUBLE_EQ(end[0], dist);
    EXPECT_DOUBLE_EQ(end[1], -dist);
    EXPECT_DOUBLE_EQ(v[0], 0.0);
    // Joint 2 is the slower one and sets the time: it reaches its velocity limit on the long move.
    const std::vector<double> mid = traj.Sample(0.5 * traj.duration_s(), &v);
    EXPECT_NEAR(mid[0], dist / 2, 1e-9);
    if (dist > 0.5) {
      EXPECT_NEAR(std::abs(v[1]), limits[1].max_velocity, 1e-9);
    }
  }
  EXPECT_EQ(JointTrajectory({0.3, 0.3}, {0.3, 0.3}, limits).duration_s(), 0.0);
}

TEST(SettleDetector, NeedsConsecutiveCyclesInsidePositionAndVelocityTolerance) {
  SettleOptions o;
  o.position_tolerance_rad = 1e-3;
  o.velocity_tolerance_rad_s = 1e-2;
  o.cycles = 3;
  SettleDetector d(o);
  std::vector<JointState> s(2);
  const std::vector<double> goal = {0.5, -0.5};
  s[0].position_rad = 0.5005;
  s[1].position_rad = -0.5;
  EXPECT_FALSE(d.Update(goal, s));
  EXPECT_FALSE(d.Update(goal, s));
  s[1].velocity_rad_s = 0.02;  // passing through the goal too fast
  EXPECT_FALSE(d.Update(goal, s));
  EXPECT_EQ(d.consecutive(), 0);
  s[1].velocity_rad_s = 0.0;
  EXPECT_FALSE(d.Update(goal, s));
  EXPECT_FALSE(d.Update(goal, s));
  EXPECT_TRUE(d.Update(goal, s));
  s[0].position_rad = 0.502;  // out of tolerance again
  EXPECT_FALSE(d.Update(goal, s));
  s[0].position_rad = 0.5;
  s[0].fault = true;
  EXPECT_FALSE(d.Update(goal, s));
}

TEST(JointHistory, FindsTheReadingNearestInTimeAndForgetsTheOldest) {
  JointHistory h(3);
  JointSample out;
  EXPECT_FALSE(h.Nearest(0, &out));
  for (std::int64_t t : {100, 200, 300, 400}) h.Push({t, {double(t)}, {0.0}});
  EXPECT_EQ(h.size(), 3u);
  ASSERT_TRUE(h.Nearest(0, &out));
  EXPECT_EQ(out.stamp_ns, 200);
  ASSERT_TRUE(h.Nearest(260, &out));
  EXPECT_EQ(out.stamp_ns, 300);
  ASSERT_TRUE(h.Nearest(240, &out));
  EXPECT_EQ(out.stamp_ns, 200);
  ASSERT_TRUE(h.Nearest(10000, &out));
  EXPECT_EQ(out.stamp_ns, 400);
}

struct LoopFixture : ::testing::Test {
  void SetUp() override {
    bus = std::make_unique<IdealJointBus>(std::vector<std::string>{"waist", "elbow"}, TwoJoints());
    ASSERT_TRUE(bus->Open());
    ASSERT_TRUE(bus->Enable());
    options.settle.cycles = 10;
    options.settle.timeout_s = 3.0;
    loop = std::make_unique<ControlLoop>(bus.get(), TwoJoints(), options);
    ASSERT_TRUE(loop->Start());
  }
  void TearDown() override { loop->Stop(); }
  std::unique_ptr<IdealJointBus> bus;
  ControlOptions options;
  std::unique_ptr<ControlLoop> loop;
};

TEST_F(LoopFixture, MovesToTheGoalAndReportsWhenSettled) {
  ASSERT_TRUE(loop->MoveTo({0.2, -0.1}));
  std::int64_t settled_ns = 0;
  const Status st = loop->WaitSettled(3.0, nullptr, &settled_ns);
  ASSERT_TRUE(st) << st.message();
  JointSample s;
  ASSERT_TRUE(loop->Nearest(settled_ns, &s));
  EXPECT_EQ(s.stamp_ns, settled_ns);
  EXPECT_NEAR(s.position_rad[0], 0.2, options.settle.position_tolerance_rad);
  EXPECT_NEAR(s.position_rad[1], -0.1, options.settle.position_tolerance_rad);
  const ControlTiming t = loop->timing();
  EXPECT_GT(t.cycles, 20);
  EXPECT_DOUBLE_EQ(t.rate_hz, 250.0);
  EXPECT_GE(t.latency_max_us, t.latency_p99_us);
  EXPECT_GE(t.latency_p99_us, 0.0);
}

TEST_F(LoopFixture, RejectsGoalsOutsideTheLimitsWithoutMoving) {
  const Status st = loop->MoveTo({0.2, 1.5});
  ASSERT_FALSE(st);
  EXPECT_NE(st.message().find("elbow"), std::string::npos) << st.message();
  EXPECT_FALSE(loop->MoveTo({0.2}));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const std::vector<double> q = bus->TruePositions();
  EXPECT_EQ(q[0], 0.0);
  EXPECT_EQ(q[1], 0.0);
}

TEST_F(LoopFixture, DriveFaultStopsTheMoveAndIsReportedUntilRecovered) {
  std::atomic<int> callbacks{0};
  loop->SetFaultCallback([&](const std::string&) { ++callbacks; });
  ASSERT_TRUE(loop->MoveTo({0.8, 0.0}));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  bus->InjectFault(0, "EMCY 0x2310 over-current");
  const Status st = loop->WaitSettled(3.0, nullptr);
  ASSERT_FALSE(st);
  EXPECT_NE(st.message().find("over-current"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("waist"), std::string::npos) << st.message();
  EXPECT_FALSE(loop->MoveTo({0.0, 0.0}));
  const double where = bus->TruePositions()[0];
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(bus->TruePositions()[0], where);  // stopped, not still moving
  EXPECT_LT(where, 0.8);
  EXPECT_EQ(callbacks.load(), 1);
  ASSERT_TRUE(loop->Recover());
  ASSERT_TRUE(loop->MoveTo({0.0, 0.0}));
  EXPECT_TRUE(loop->WaitSettled(3.0, nullptr));
}

TEST_F(LoopFixture, StuckEncoderBecomesAFollowingErrorFault) {
  bus->FreezeEncoder(1, true);
  ASSERT_TRUE(loop->MoveTo({0.0, 0.5}));
  const Status st = loop->WaitSettled(3.0, nullptr);
  ASSERT_FALSE(st);
  EXPECT_NE(st.message().find("following error"), std::string::npos) << st.message();
}

TEST_F(LoopFixture, WaitingForSettleTimesOutAndHonoursCancel) {
  ASSERT_TRUE(loop->MoveTo({0.9, 0.9}));  // takes about 1.2 s
  const Status st = loop->WaitSettled(0.1, nullptr);
  ASSERT_FALSE(st);
  EXPECT_NE(st.message().find("did not settle within"), std::string::npos) << st.message();
  std::atomic<bool> cancel{true};
  const Status c = loop->WaitSettled(3.0, &cancel);
  ASSERT_FALSE(c);
  EXPECT_NE(c.message().find("cancelled"), std::string::npos);
}

}  // namespace
}  // namespace armeye
