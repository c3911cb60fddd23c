#include "armeye/perception/dml.hpp"

#include <random>

#include <gtest/gtest.h>
#include <Eigen/Eigenvalues>

namespace armeye {
namespace {

// Similar pairs differ a little in every feature; dissimilar pairs differ as much in features 0,
// 1 and 3 but strongly in feature 2 (depth): only feature 2 separates the classes.
std::vector<DmlTriplet> Constructed(int n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> small(0, 0.3), big(0.6, 1.0);
  std::uniform_int_distribution<int> type(0, 2);
  std::vector<DmlTriplet> t(static_cast<std::size_t>(n));
  for (auto& x : t) {
    x.rho_similar = {small(rng), small(rng), 0.2 * small(rng), small(rng)};
    x.rho_dissimilar = {small(rng), small(rng), big(rng), small(rng)};
    x.type_similar = type(rng);
    x.type_dissimilar = type(rng);
  }
  return t;
}

TEST(DistanceMetricLearning, SeparatesAConstructedSetAndStaysPsd) {
  const auto train = Constructed(600, 1);
  DmlOptions o;
  const std::array<Eigen::Matrix4d, 3> identity = {
      Eigen::Matrix4d::Identity(), Eigen::Matrix4d::Identity(), Eigen::Matrix4d::Identity()};
  int v0 = 0;
  const double before = DmlObjective(train, identity, o.mu, &v0);
  const DmlResult r = LearnMetric(train, o);
  EXPECT_LT(r.objective, before);
  EXPECT_LT(r.violations, v0);
  for (const auto& m : r.metrics) {
    EXPECT_TRUE(m.isApprox(m.transpose(), 1e-9));
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(m);
    EXPECT_GE(es.eigenvalues().minCoeff(), -1e-9);  // eq. 4.17
    // The depth feature carries the weight.
    for (int i : {0, 1, 3}) EXPECT_GT(m(2, 2), m(i, i));
  }
  // Held-out triplets: the learned distance orders almost all of them right.
  const auto test = Constructed(400, 2);
  int right = 0;
  for (const auto& t : test) {
    const double ds =
        t.rho_similar.dot(r.metrics[static_cast<std::size_t>(t.type_similar)] * t.rho_similar);
    const double dd = t.rho_dissimilar.dot(r.metrics[static_cast<std::size_t>(t.type_dissimilar)] *
                                           t.rho_dissimilar);
    right += dd > ds;
  }
  EXPECT_GT(right, 390);
}

TEST(DistanceMetricLearning, ProjectionRemovesNegativeEigenvaluesOnly) {
  Eigen::Matrix4d m = Eigen::Vector4d(2, -1, 0.5, -3).asDiagonal();
  const Eigen::Matrix4d p = ProjectPsd(m);
  EXPECT_TRUE(p.isApprox(Eigen::Matrix4d(Eigen::Vector4d(2, 0, 0.5, 0).asDiagonal()), 1e-12));
  const Eigen::Matrix4d psd = Eigen::Matrix4d::Identity() * 0.7;
  EXPECT_TRUE(ProjectPsd(psd).isApprox(psd, 1e-12));
}

TEST(DistanceMetricLearning, RejectsBadJunctionTypesAndOptions) {
  std::vector<DmlTriplet> t(1);
  t[0].type_similar = 3;
  EXPECT_THROW(LearnMetric(t, {}), std::invalid_argument);
  DmlOptions o;
  o.eta = 0;
  std::string error;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("eta"), std::string::npos);
}

}  // namespace
}  // namespace armeye
