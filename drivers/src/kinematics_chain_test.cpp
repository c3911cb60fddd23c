#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "armeye/drivers/kinematics.hpp"

namespace armeye {
namespace {

constexpr double kPi = 3.14159265358979323846;
double Deg(double d) {
  return d * kPi / 180.0;
}
const char* const kNames[] = {"j1", "j2", "j3", "j4", "j5", "j6"};

JointLimits Limits(double lo_deg, double hi_deg) {
  JointLimits l;
  l.min_position = Deg(lo_deg);
  l.max_position = Deg(hi_deg);
  l.max_velocity = 1.0;
  l.max_acceleration = 4.0;
  return l;
}

// PUMA 560 (standard DH, Corke): 6 joints, reaches full poses.
KinematicChain Puma() {
  std::vector<DhJoint> j(6);
  const double a[] = {0, 0.4318, 0.0203, 0, 0, 0};
  const double alpha[] = {kPi / 2, 0, -kPi / 2, kPi / 2, -kPi / 2, 0};
  const double d[] = {0, 0, 0.15005, 0.4318, 0, 0};
  for (int i = 0; i < 6; ++i) {
    j[i].name = kNames[i];
    j[i].a_m = a[i];
    j[i].alpha_rad = alpha[i];
    j[i].d_m = d[i];
    j[i].limits = Limits(-170, 170);
  }
  return KinematicChain(j, DhConvention::kStandard);
}

// A 5-axis arm like the thesis' (waist, shoulder, elbow, wrist pitch, wrist roll) with the camera
// looking sideways off the roll axis.
KinematicChain FiveAxis() {
  std::vector<DhJoint> j(5);
  const double a[] = {0, 0.254, 0.254, 0, 0};
  const double alpha[] = {kPi / 2, 0, 0, kPi / 2, 0};
  const double d[] = {0.254, 0, 0, 0, 0.05};
  const double offset[] = {0, kPi / 2, 0, kPi / 2, 0};
  const double lo[] = {-175, -110, -135, -120, -180}, hi[] = {175, 110, 135, 120, 180};
  for (int i = 0; i < 5; ++i) {
    j[i].name = kNames[i];
    j[i].a_m = a[i];
    j[i].alpha_rad = alpha[i];
    j[i].d_m = d[i];
    j[i].theta_offset_rad = offset[i];
    j[i].limits = Limits(lo[i], hi[i]);
  }
  Eigen::Isometry3d T_flange_camera = Eigen::Isometry3d::Identity();
  Eigen::Matrix3d R;
  R << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  T_flange_camera.linear() = R;
  T_flange_camera.translation() = Eigen::Vector3d(0.03, 0.0, 0.06);
  return KinematicChain(j, DhConvention::kStandard, Eigen::Isometry3d::Identity(), T_flange_camera);
}

std::vector<double> RandomInside(const KinematicChain& c, std::mt19937* rng, double margin = 0.8) {
  std::vector<double> q;
  for (const DhJoint& j : c.joints()) {
    const double mid = 0.5 * (j.limits.min_position + j.limits.max_position);
    const double half = 0.5 * (j.limits.max_position - j.limits.min_position) * margin;
    q.push_back(std::uniform_real_distribution<double>(mid - half, mid + half)(*rng));
  }
  return q;
}

TEST(KinematicChain, ForwardMatchesPlanarTwoLinkFormulaInBothConventions) {
  std::vector<DhJoint> std_rows(2);
  std_rows[0].a_m = 0.3;
  std_rows[1].a_m = 0.2;
  const KinematicChain standard(std_rows, DhConvention::kStandard);
  // Modified DH carries a_{i-1}: the same arm is rows (0, 0.3) plus a fixed tool of 0.2 along x.
  std::vector<DhJoint> mod_rows(2);
  mod_rows[1].a_m = 0.3;
  Eigen::Isometry3d tool = Eigen::Isometry3d::Identity();
  tool.translation().x() = 0.2;
  const KinematicChain modified(mod_rows, DhConvention::kModified, Eigen::Isometry3d::Identity(),
                                tool);
  for (double q1 : {0.0, 0.4, -1.2}) {
    for (double q2 : {0.0, 0.9, -2.0}) {
      const Eigen::Vector3d expected(0.3 * std::cos(q1) + 0.2 * std::cos(q1 + q2),
                                     0.3 * std::sin(q1) + 0.2 * std::sin(q1 + q2), 0.0);
      EXPECT_LT((standard.Forward({q1, q2}).translation() - expected).norm(), 1e-12);
      EXPECT_LT((modified.Forward({q1, q2}).translation() - expected).norm(), 1e-12);
    }
  }
}

TEST(KinematicChain, PrismaticJointAddsToLinkOffset) {
  std::vector<DhJoint> rows(1);
  rows[0].prismatic = true;
  rows[0].d_m = 0.1;
  rows[0].limits.min_position = 0.0;
  rows[0].limits.max_position = 0.5;
  const KinematicChain c(rows, DhConvention::kStandard);
  EXPECT_NEAR(c.Forward({0.25}).translation().z(), 0.35, 1e-12);
  EXPECT_NEAR(c.Jacobian({0.25})(2, 0), 1.0, 1e-12);
}

TEST(KinematicChain, JacobianMatchesNumericalDerivative) {
  std::mt19937 rng(7);
  for (const KinematicChain& c : {Puma(), FiveAxis()}) {
    for (int trial = 0; trial < 10; ++trial) {
      const std::vector<double> q = RandomInside(c, &rng);
      const Eigen::MatrixXd J = c.Jacobian(q);
      const Eigen::Isometry3d T0 = c.Forward(q);
      for (std::size_t i = 0; i < q.size(); ++i) {
        std::vector<double> qp = q;
        const double h = 1e-7;
        qp[i] += h;
        const Eigen::Isometry3d T1 = c.Forward(qp);
        const Eigen::Vector3d dp = (T1.translation() - T0.translation()) / h;
        const Eigen::Vector3d dw = RotationError(T1.linear(), T0.linear()) / h;
        const auto col = static_cast<Eigen::Index>(i);
        EXPECT_LT((dp - J.block<3, 1>(0, col)).norm(), 1e-5);
        EXPECT_LT((dw - J.block<3, 1>(3, col)).norm(), 1e-5);
      }
    }
  }
}

TEST(KinematicChain, InverseOfForwardRecoversSixJointPoses) {
  const KinematicChain c = Puma();
  std::mt19937 rng(11);
  int full = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const std::vector<double> q = RandomInside(c, &rng, 0.6);
    const Eigen::Isometry3d T = c.Forward(q);
    std::vector<double> seed = q;
    for (double& s : seed) s += std::uniform_real_distribution<double>(-0.3, 0.3)(rng);
    const IkResult r = c.InverseKinematics(T, seed);
    ASSERT_TRUE(r.ok());
    std::string why;
    EXPECT_TRUE(c.WithinLimits(r.q, &why)) << why;
    const Eigen::Isometry3d Tr = c.Forward(r.q);
    EXPECT_LT((Tr.translation() - T.translation()).norm(), 1e-5);
    if (r.mode == IkResult::Mode::kFullPose) {
      ++full;
      EXPECT_LT(RotationError(T.linear(), Tr.linear()).norm(), 1e-4);
    }
  }
  EXPECT_EQ(full, 40);
}

TEST(KinematicChain, FiveJointArmReachesPosesItCanHoldExactly) {
  const KinematicChain c = FiveAxis();
  std::mt19937 rng(3);
  for (int trial = 0; trial < 30; ++trial) {
    const std::vector<double> q = RandomInside(c, &rng, 0.5);
    const Eigen::Isometry3d T = c.Forward(q);
    std::vector<double> seed = q;
    for (double& s : seed) s += std::uniform_real_distribution<double>(-0.2, 0.2)(rng);
    const IkResult r = c.InverseKinematics(T, seed);
    ASSERT_EQ(r.mode, IkResult::Mode::kFullPose) << "trial " << trial;
    EXPECT_LT(r.position_error_m, 1e-5);
    EXPECT_LT(r.orientation_error_rad, 1e-4);
  }
}

TEST(KinematicChain, FiveJointArmSolvesPositionFirstWhenOrientationIsUnreachable) {
  const KinematicChain c = FiveAxis();
  const std::vector<double> q0 = {0.2, 0.3, -0.9, -0.9, 0.1};
  Eigen::Isometry3d T = c.Forward(q0);
  // Roll the camera about its optical axis: with five joints and this mounting, that is one of the
  // directions the arm cannot produce while keeping the position.
  T.linear() = T.linear() * Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const IkResult r = c.InverseKinematics(T, q0);
  ASSERT_EQ(r.mode, IkResult::Mode::kPositionFirst);
  EXPECT_LT(r.position_error_m, 1e-5);
  EXPECT_GT(r.orientation_error_rad, 1e-3);
  EXPECT_LT(r.orientation_error_rad, 0.3 + 1e-6);  // no worse than not rotating at all

  IkOptions strict;
  strict.allow_position_only = false;
  EXPECT_EQ(c.InverseKinematics(T, q0, strict).mode, IkResult::Mode::kFailed);
}

TEST(KinematicChain, InverseNeverLeavesJointLimitsAndFailsOutOfReach) {
  const KinematicChain c = FiveAxis();
  Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
  far.translation() = Eigen::Vector3d(2.0, 0.0, 0.3);  // reach is about 0.6 m
  const IkResult r = c.InverseKinematics(far, std::vector<double>(5, 0.0));
  EXPECT_EQ(r.mode, IkResult::Mode::kFailed);
  std::string why;
  EXPECT_TRUE(c.WithinLimits(r.q, &why)) << why;
  EXPECT_GT(r.position_error_m, 1.0);
}

TEST(KinematicChain, WithinLimitsNamesTheOffendingJoint) {
  const KinematicChain c = FiveAxis();
  std::string why;
  EXPECT_FALSE(c.WithinLimits({0, 0, Deg(140), 0, 0}, &why));
  EXPECT_NE(why.find("j3"), std::string::npos) << why;
  EXPECT_FALSE(c.WithinLimits({0, 0, 0}, &why));
  EXPECT_FALSE(c.WithinLimits({0, 0, NAN, 0, 0}, &why));
  const std::vector<double> clamped = c.Clamp({Deg(200), 0, 0, 0, 0});
  EXPECT_DOUBLE_EQ(clamped[0], Deg(175));
}

TEST(KinematicChain, RejectsInvalidRowsWithTheJointName) {
  std::vector<DhJoint> rows(1);
  rows[0].name = "wrist";
  rows[0].limits.min_position = 1.0;
  rows[0].limits.max_position = -1.0;
  try {
    KinematicChain c(rows, DhConvention::kStandard);
    FAIL() << "accepted min > max";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("wrist"), std::string::npos) << e.what();
  }
  EXPECT_THROW(KinematicChain({}, DhConvention::kStandard), std::invalid_argument);
  EXPECT_THROW(FiveAxis().Forward({0.0}), std::invalid_argument);
}

}  // namespace
}  // namespace armeye
