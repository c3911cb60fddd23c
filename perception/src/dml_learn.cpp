#include <cmath>
#include <stdexcept>

#include <Eigen/Eigenvalues>

#include "armeye/perception/dml.hpp"

namespace armeye {
namespace {

double Quad(const Eigen::Vector4d& r, const Eigen::Matrix4d& L) {
  return r.dot(L * r);
}

}  // namespace

bool DmlOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* m) {
    if (error) *error = std::string("distance metric learning: ") + m;
    return false;
  };
  if (!(mu >= 0) || !std::isfinite(mu)) return fail("mu must be >= 0");
  if (!(eta > 0) || !std::isfinite(eta)) return fail("eta must be positive");
  if (iterations < 0) return fail("iterations must be >= 0");
  if (!(tolerance >= 0)) return fail("tolerance must be >= 0");
  return true;
}

Eigen::Matrix4d ProjectPsd(const Eigen::Matrix4d& m) {
  const Eigen::Matrix4d sym = 0.5 * (m + m.transpose());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> es(sym);
  const Eigen::Vector4d l = es.eigenvalues().cwiseMax(0.0);  // eq. 4.17
  return es.eigenvectors() * l.asDiagonal() * es.eigenvectors().transpose();
}

double DmlObjective(const std::vector<DmlTriplet>& triplets,
                    const std::array<Eigen::Matrix4d, 3>& L, double mu, int* violations) {
  double reg = 0;
  for (const auto& m : L) reg += 0.5 * m.squaredNorm();
  double hinge = 0;
  int v = 0;
  for (const DmlTriplet& t : triplets) {
    const double margin = Quad(t.rho_dissimilar, L[static_cast<std::size_t>(t.type_dissimilar)]) -
                          Quad(t.rho_similar, L[static_cast<std::size_t>(t.type_similar)]);
    if (margin < 1.0) {
      hinge += 1.0 - margin;
      ++v;
    }
  }
  if (violations) *violations = v;
  return reg + (triplets.empty() ? 0.0 : mu / static_cast<double>(triplets.size()) * hinge);
}

DmlResult LearnMetric(const std::vector<DmlTriplet>& triplets, const DmlOptions& o,
                      const std::array<Eigen::Matrix4d, 3>* init) {
  std::string error;
  if (!o.IsValid(&error)) throw std::invalid_argument(error);
  for (const DmlTriplet& t : triplets) {
    if (t.type_similar < 0 || t.type_similar > 2 || t.type_dissimilar < 0 ||
        t.type_dissimilar > 2) {
      throw std::invalid_argument("distance metric learning: junction type must be 0, 1 or 2");
    }
    if (!t.rho_similar.allFinite() || !t.rho_dissimilar.allFinite()) {
      throw std::invalid_argument("distance metric learning: rho must be finite");
    }
  }
  DmlResult r;
  for (auto& m : r.metrics) m = Eigen::Matrix4d::Identity();
  if (init) {
    for (int a = 0; a < 3; ++a)
      r.metrics[static_cast<std::size_t>(a)] = ProjectPsd((*init)[static_cast<std::size_t>(a)]);
  }
  const double w = triplets.empty() ? 0.0 : o.mu / static_cast<double>(triplets.size());
  double prev = DmlObjective(triplets, r.metrics, o.mu);
  // Outer products C = rho rho' of every pair, computed once (eq. 4.15 uses tr(C L)).
  std::vector<Eigen::Matrix4d> c_sim(triplets.size()), c_dis(triplets.size());
  for (std::size_t i = 0; i < triplets.size(); ++i) {
    c_sim[i] = triplets[i].rho_similar * triplets[i].rho_similar.transpose();
    c_dis[i] = triplets[i].rho_dissimilar * triplets[i].rho_dissimilar.transpose();
  }
  for (int it = 0; it < o.iterations; ++it) {
    // Subgradient (eq. 4.15) over the violating triplets K.
    std::array<Eigen::Matrix4d, 3> G = r.metrics;
    for (std::size_t i = 0; i < triplets.size(); ++i) {
      const DmlTriplet& t = triplets[i];
      const auto ts = static_cast<std::size_t>(t.type_similar);
      const auto td = static_cast<std::size_t>(t.type_dissimilar);
      const double margin = (c_dis[i].cwiseProduct(r.metrics[td])).sum() -
                            (c_sim[i].cwiseProduct(r.metrics[ts])).sum();
      if (margin >= 1.0) continue;
      G[ts] += w * c_sim[i];
      G[td] -= w * c_dis[i];
    }
    for (int a = 0; a < 3; ++a) {  // eq. 4.16, then the projection of eq. 4.17
      auto& m = r.metrics[static_cast<std::size_t>(a)];
      m = ProjectPsd(m - o.eta * G[static_cast<std::size_t>(a)]);
    }
    r.iterations = it + 1;
    const double obj = DmlObjective(triplets, r.metrics, o.mu);
    if (std::abs(prev - obj) <= o.tolerance * std::max(1.0, std::abs(prev))) {
      prev = obj;
      break;
    }
    prev = obj;
  }
  r.objective = DmlObjective(triplets, r.metrics, o.mu, &r.violations);
  return r;
}

}  // namespace armeye
