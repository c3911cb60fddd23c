#include "armeye/perception/handle_eval.hpp"

#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

namespace armeye {
namespace {

constexpr double kPi = 3.14159265358979323846;

OrientedBox Box(const Eigen::Vector3d& c, const Eigen::Vector3d& size, double yaw = 0.0,
                double pitch = 0.0) {
  OrientedBox b;
  b.center_m = c;
  b.size_m = size;
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()))
                                .toRotationMatrix();
  b.axes = R.transpose();  // rows are the rotated axes
  return b;
}

// Monte-Carlo estimate over the bounding cube of a, for cross-checking the exact volume.
double MonteCarloIntersection(const OrientedBox& a, const OrientedBox& b, int n, unsigned seed) {
  std::mt19937 rng(seed);
  const double r = 0.5 * a.size_m.norm();
  std::uniform_real_distribution<double> u(-r, r);
  int hits = 0;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d p = a.center_m + Eigen::Vector3d(u(rng), u(rng), u(rng));
    hits += a.Contains(p) && b.Contains(p) ? 1 : 0;
  }
  return std::pow(2 * r, 3) * hits / n;
}

TEST(OrientedBoxIoU, IsOneForIdenticalBoxesAndZeroForDisjointOnes) {
  const OrientedBox a = Box({0.1, 0.2, 0.3}, {0.12, 0.03, 0.06}, 0.4, 0.2);
  EXPECT_NEAR(OrientedBoxIoU(a, a), 1.0, 1e-9);
  OrientedBox far = a;
  far.center_m.x() += 1.0;
  EXPECT_EQ(OrientedBoxIoU(a, far), 0.0);
  OrientedBox flat = a;
  flat.size_m.z() = 0;
  EXPECT_EQ(OrientedBoxIoU(a, flat), 0.0);
}

TEST(OrientedBoxIoU, IsOneThirdForAHalfShift) {
  const OrientedBox a = Box({0, 0, 0}, {1, 1, 1});
  const OrientedBox b = Box({0.5, 0, 0}, {1, 1, 1});  // shares four face planes with a
  EXPECT_NEAR(OrientedBoxIntersectionVolume(a, b), 0.5, 1e-12);
  EXPECT_NEAR(OrientedBoxIoU(a, b), 1.0 / 3.0, 1e-12);
}

TEST(OrientedBoxIoU, MatchesTheOctagonOfTwoSquaresAt45Degrees) {
  const OrientedBox a = Box({0, 0, 0}, {1, 1, 1});
  const OrientedBox b = Box({0, 0, 0}, {1, 1, 1}, kPi / 4);
  const double octagon = 2.0 * (std::sqrt(2.0) - 1.0);  // area of the regular octagon
  EXPECT_NEAR(OrientedBoxIntersectionVolume(a, b), octagon, 1e-12);
  EXPECT_NEAR(OrientedBoxIoU(a, b), octagon / (2.0 - octagon), 1e-12);
}

TEST(OrientedBoxIoU, AgreesWithMonteCarloOnRandomBoxes) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> ang(-0.5, 0.5), off(-0.03, 0.03), sz(0.02, 0.12);
  for (int t = 0; t < 10; ++t) {
    const OrientedBox a = Box({0, 0, 0}, {sz(rng), sz(rng), sz(rng)}, ang(rng), ang(rng));
    const OrientedBox b =
        Box({off(rng), off(rng), off(rng)}, {sz(rng), sz(rng), sz(rng)}, ang(rng), ang(rng));
    const double exact = OrientedBoxIntersectionVolume(a, b);
    const double mc = MonteCarloIntersection(a, b, 400000, 10 + t);
    const double cube = std::pow(a.size_m.norm(), 3);
    EXPECT_NEAR(exact, mc, 0.003 * cube) << "case " << t;
    EXPECT_NEAR(OrientedBoxIntersectionVolume(b, a), exact, 1e-12 * cube);
  }
}

TEST(CompareHandleBoxes, FindsNoErrorForThePerfectBox) {
  const OrientedBox t = Box({0.5, 0, 1}, {0.12, 0.03, 0.06}, 0.3);
  const HandleErrors e = CompareHandleBoxes(t, t, t.axes.row(2).transpose());
  EXPECT_NEAR(e.center_error_m, 0, 1e-12);
  EXPECT_NEAR(e.iou, 1, 1e-9);
  EXPECT_NEAR(e.normal_error_deg, 0, 1e-6);
  EXPECT_EQ(e.Types(), "");
  EXPECT_NEAR(e.front_protrusion_m, 0, 1e-12);
}

TEST(CompareHandleBoxes, TellsTheThesisErrorTypesApart) {
  const OrientedBox t = Box({0, 0, 0}, {0.12, 0.03, 0.06});  // axes x long, y second, z normal
  const Eigen::Vector3d n = t.axes.row(2).transpose();
  // F: the box stops 5 mm short of the handle's front (its back stays on the door).
  OrientedBox shallow = t;
  shallow.size_m.z() -= 0.005;
  shallow.center_m.z() -= 0.0025;
  HandleErrors e = CompareHandleBoxes(t, shallow, n);
  EXPECT_EQ(e.Types(), "F");
  EXPECT_NEAR(e.front_protrusion_m, 0.005, 1e-12);
  EXPECT_NEAR(e.size_error_m.z(), -0.005, 1e-12);
  // S: 1 cm too short at one end of the lever.
  OrientedBox short_lever = t;
  short_lever.size_m.x() -= 0.01;
  short_lever.center_m.x() -= 0.005;
  EXPECT_EQ(CompareHandleBoxes(t, short_lever, n).Types(), "S");
  // L: 5 mm too far out in front.
  OrientedBox deep = t;
  deep.size_m.z() += 0.005;
  deep.center_m.z() += 0.0025;
  EXPECT_EQ(CompareHandleBoxes(t, deep, n).Types(), "L");
  // M: the door normal is 4 degrees off (the box itself is right).
  const Eigen::Vector3d tilted = Eigen::AngleAxisd(4 * kPi / 180, Eigen::Vector3d::UnitY()) * n;
  e = CompareHandleBoxes(t, t, tilted);
  EXPECT_EQ(e.Types(), "M");
  EXPECT_NEAR(e.normal_error_deg, 4, 1e-9);
}

TEST(CompareHandleBoxes, MatchesSizesToTheMostParallelAxis) {
  const OrientedBox t = Box({0, 0, 0}, {0.06, 0.05, 0.05});
  OrientedBox swapped = Box({0, 0, 0}, {0.05, 0.06, 0.05}, kPi / 2);  // long axis along y
  const HandleErrors e = CompareHandleBoxes(t, swapped, t.axes.row(2).transpose());
  EXPECT_LT(e.size_error_m.cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(e.iou, 1.0, 1e-9);
  HandleErrorOptions bad;
  bad.protrusion_tolerance_m = -1;
  EXPECT_THROW(CompareHandleBoxes(t, t, t.axes.row(2).transpose(), bad), std::invalid_argument);
}

}  // namespace
}  // namespace armeye
