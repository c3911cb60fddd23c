#include "armeye/core/geometry.hpp"

#include <gtest/gtest.h>

namespace armeye {
namespace {

std::vector<double> Pose() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).matrix();
  T.translation() = Eigen::Vector3d(0.1, 0.2, 0.3);
  return RowMajor(T);
}

TEST(RigidFromRowMajor, AcceptsARigidTransformAndKeepsIt) {
  Eigen::Isometry3d T;
  std::string error;
  ASSERT_TRUE(RigidFromRowMajor(Pose(), &T, &error)) << error;
  EXPECT_NEAR(T.translation().z(), 0.3, 1e-12);
  EXPECT_EQ(RowMajor(T).size(), 16u);
}

TEST(RigidFromRowMajor, RejectsTheWrongCountOfNumbers) {
  Eigen::Isometry3d T;
  std::string error;
  std::vector<double> v = Pose();
  v.pop_back();
  EXPECT_FALSE(RigidFromRowMajor(v, &T, &error));
  EXPECT_NE(error.find("expected 16 numbers"), std::string::npos) << error;
}

TEST(RigidFromRowMajor, RejectsANonOrthonormalRotation) {
  Eigen::Isometry3d T;
  std::string error;
  std::vector<double> v = Pose();
  v[0] *= 1.001;
  EXPECT_FALSE(RigidFromRowMajor(v, &T, &error));
  EXPECT_NE(error.find("not orthonormal"), std::string::npos) << error;
}

TEST(RigidFromRowMajor, RejectsALastRowOtherThan0001) {
  Eigen::Isometry3d T;
  std::string error;
  std::vector<double> v = Pose();
  v[14] = 0.5;
  EXPECT_FALSE(RigidFromRowMajor(v, &T, &error));
  EXPECT_NE(error.find("last row"), std::string::npos) << error;
}

TEST(RigidFromRowMajor, RejectsAReflection) {
  Eigen::Isometry3d T;
  std::string error;
  std::vector<double> v = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, -1, 0, 0, 0, 0, 1};
  EXPECT_FALSE(RigidFromRowMajor(v, &T, &error));
  EXPECT_NE(error.find("reflection"), std::string::npos) << error;
}

TEST(RigidFromRowMajor, AcceptsSixDigitRoundingAndReturnsAnExactRotation) {
  std::vector<double> v = Pose();
  for (double& x : v) x = std::round(x * 1e6) / 1e6;
  Eigen::Isometry3d T;
  std::string error;
  ASSERT_TRUE(RigidFromRowMajor(v, &T, &error)) << error;
  const Eigen::Matrix3d R = T.linear();
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-12);
}

}  // namespace
}  // namespace armeye
