#include "armeye/perception/depth_triangulation.hpp"

#include <gtest/gtest.h>
#include <Eigen/Geometry>

namespace armeye {
namespace {

TEST(TriangulateClosestApproach, RecoversAPointSeenByTwoCameras) {
  const Eigen::Vector3d p(0.1, -0.05, 0.8);    // in C
  const Eigen::Vector3d t_C(0.03, 0.01, 0.0);  // C' centre in C
  const Eigen::Matrix3d R_CCp = Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Vector3d v = p / p.z();                         // [q, f] with f = 1
  const Eigen::Vector3d p_Cp = R_CCp.transpose() * (p - t_C);  // the point in C'
  const Eigen::Vector3d v_prime = R_CCp * (p_Cp / p_Cp.z());   // eq. 2.2's v' = R_CC' [q', f]
  const auto got = TriangulateClosestApproach(v, v_prime, t_C);
  ASSERT_TRUE(got.has_value());
  EXPECT_NEAR((*got - p).norm(), 0.0, 1e-12);
}

TEST(TriangulateClosestApproach, ReturnsTheMidpointOfSkewRays) {
  // Ray 1 along +z from the origin; ray 2 along +x through (0, 0.02, 1) (offset 2 cm in y).
  const auto got = TriangulateClosestApproach(Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(1, 0, 0),
                                              Eigen::Vector3d(-1, 0.02, 1));
  ASSERT_TRUE(got.has_value());
  EXPECT_NEAR((*got - Eigen::Vector3d(0, 0.01, 1)).norm(), 0.0, 1e-12);
}

TEST(TriangulateClosestApproach, RejectsNearParallelRays) {
  const Eigen::Vector3d v(0, 0, 1);
  EXPECT_FALSE(TriangulateClosestApproach(v, v, Eigen::Vector3d(0.1, 0, 0)).has_value());
  const Eigen::Vector3d almost(1e-6, 0, 1);
  EXPECT_FALSE(TriangulateClosestApproach(v, almost, Eigen::Vector3d(0.1, 0, 0), 1e-4));
}

TEST(TriangulateClosestApproach, RejectsPointsBehindACamera) {
  // The rays x = 0 and (0.1, 0, 0) + beta (0.1, 0, 1) meet at z = -1 (alpha = beta = -1).
  EXPECT_FALSE(TriangulateClosestApproach(Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0.1, 0, 1),
                                          Eigen::Vector3d(0.1, 0, 0))
                   .has_value());
}

}  // namespace
}  // namespace armeye
