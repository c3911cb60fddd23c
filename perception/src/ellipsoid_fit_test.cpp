#include "armeye/perception/ellipsoid.hpp"

#include <random>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

namespace armeye {
namespace {

// Points on the surface of an ellipsoid (centre c, semi-axes r along the columns of R), only the
// half facing a camera at the origin (a depth sensor's view), with Gaussian noise.
std::vector<Eigen::Vector3d> VisibleHalf(const Eigen::Vector3d& c, const Eigen::Vector3d& r,
                                         const Eigen::Matrix3d& R, double noise_m, int n,
                                         std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, 1), e(0, noise_m);
  std::vector<Eigen::Vector3d> pts;
  while (static_cast<int>(pts.size()) < n) {
    const Eigen::Vector3d u = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
    const Eigen::Vector3d p = c + R * r.cwiseProduct(u);
    const Eigen::Vector3d normal = (R * u.cwiseQuotient(r)).normalized();
    if (normal.dot(p) >= 0) continue;  // faces away from the camera
    pts.push_back(p + Eigen::Vector3d(e(rng), e(rng), e(rng)));
  }
  return pts;
}

TEST(EllipsoidFit, RecoversAKnownEllipsoidFromNoisyPartialSamples) {
  const Eigen::Vector3d c(0.05, -0.02, 0.8), r(0.03, 0.045, 0.07);
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  const auto pts = VisibleHalf(c, r, R, 0.0003, 1500, 7);
  const Ellipsoid e = FitEllipsoid(pts);
  ASSERT_TRUE(e.valid);
  EXPECT_TRUE(IsEllipsoid(e.v));
  EXPECT_LT((e.center_m - c).norm(), 0.006);
  const Eigen::Vector3d sorted_r(0.03, 0.045, 0.07);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(e.radii_m[i], sorted_r[i], 0.2 * sorted_r[i]) << i;
  // Inside negative, outside positive (eq. 4.5 with the sign of 4.3).
  EXPECT_LT(e.Algebraic(c), 0);
  EXPECT_GT(e.Algebraic(c + Eigen::Vector3d(0.3, 0, 0)), 0);
  // The surface samples sit near F = 0 compared with the centre.
  double worst = 0;
  for (const auto& p : pts) worst = std::max(worst, std::abs(e.Algebraic(p)));
  EXPECT_LT(worst, 0.2 * std::abs(e.Algebraic(c)));
}

TEST(EllipsoidFit, RejectsNonEllipsoidSolutionsAndSearchesDownInK) {
  // A weakly hyperbolic surface, x^2 + y^2 - 0.02 z^2 = 0.03^2: for large k the constrained fit
  // is a hyperboloid (I K < 0, eq. C.6), so the search has to step k down until the solution is
  // an ellipsoid.
  std::vector<Eigen::Vector3d> pts;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> a(0, 2 * M_PI), h(-0.1, 0.1);
  for (int i = 0; i < 800; ++i) {
    const double t = a(rng), z = h(rng), rad = std::sqrt(0.03 * 0.03 + 0.02 * z * z);
    pts.emplace_back(rad * std::cos(t), rad * std::sin(t), 0.8 + z);
  }
  const Ellipsoid e = FitEllipsoid(pts);
  ASSERT_TRUE(e.valid);
  EXPECT_TRUE(IsEllipsoid(e.v));
  EXPECT_GT(e.tried, 1);
  EXPECT_LT(e.k, EllipsoidFitOptions{}.k_max);
  Eigen::Matrix<double, 10, 1> hyperboloid;
  hyperboloid << 1, 1, -1, 0, 0, 0, 0, 0, 0, -1;
  EXPECT_FALSE(IsEllipsoid(hyperboloid));
  Eigen::Matrix<double, 10, 1> plane = Eigen::Matrix<double, 10, 1>::Zero();
  plane[8] = 1;
  EXPECT_FALSE(IsEllipsoid(plane));
  Eigen::Matrix<double, 10, 1> sphere;
  sphere << 1, 1, 1, 0, 0, 0, 0, 0, 0, -1;
  EXPECT_TRUE(IsEllipsoid(sphere));
}

TEST(EllipsoidFit, ReportsNoEllipsoidForTooFewPointsOrBadOptions) {
  EXPECT_FALSE(FitEllipsoid({{0, 0, 1}, {0, 1, 1}, {1, 0, 1}}).valid);
  EllipsoidFitOptions o;
  o.k_min = 3;
  std::string error;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("k_min"), std::string::npos);
  EXPECT_THROW(FitEllipsoid({}, o), std::invalid_argument);
}

}  // namespace
}  // namespace armeye
