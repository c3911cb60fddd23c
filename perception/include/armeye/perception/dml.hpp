// Distance metric learning for the pairwise term (thesis 4.4.1, eqs. 4.8-4.17): a maximum-margin
// Mahalanobis pseudo-distance rho^T Lambda rho per junction type.
//
// Training set: triplets (i, j, l) with a similar pair (i, j) and a dissimilar pair (i, l), given
// as their difference vectors rho_ij and rho_il (eq. 4.10) and the junction type of each pair.
// Objective (eq. 4.14): 1/2 |Lambda|_F^2 + mu / |T| sum max(0, 1 + rho_ij' L rho_ij -
// rho_il' L rho_il), minimised by subgradient steps (eqs. 4.15, 4.16) over the violating triplets
// and a projection onto the PSD cone (eq. 4.17) after each step. A triplet whose two pairs have
// different junction types contributes rho_ij to its type's matrix and rho_il to the other's
// (the constraint couples them).
//
// Pure computation, thread-safe; throws std::invalid_argument for invalid options.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace armeye {

struct DmlOptions {
  double mu = 100.0;        ///< hinge weight of eq. 4.13
  double eta = 0.05;        ///< step size of eq. 4.16
  int iterations = 40;      ///< subgradient steps
  double tolerance = 1e-6;  ///< stop when the objective changes less than this (relative)

  bool IsValid(std::string* error) const;
};

struct DmlTriplet {
  Eigen::Vector4d rho_similar = Eigen::Vector4d::Zero();     ///< rho_ij
  Eigen::Vector4d rho_dissimilar = Eigen::Vector4d::Zero();  ///< rho_il
  int type_similar = 2;                                      ///< JunctionType index of (i, j)
  int type_dissimilar = 2;                                   ///< JunctionType index of (i, l)
};

struct DmlResult {
  std::array<Eigen::Matrix4d, 3> metrics{};  ///< Lambda+, Lambda-, Lambda-x (PSD)
  double objective = 0.0;                    ///< eq. 4.14 at the end
  int violations = 0;                        ///< triplets with a margin below 1 at the end
  int iterations = 0;                        ///< steps taken
};

/// Projection onto the PSD cone (eq. 4.17): negative eigenvalues set to 0.
Eigen::Matrix4d ProjectPsd(const Eigen::Matrix4d& m);

/// Value of eq. 4.14 (and the number of margin violations) for the given matrices.
double DmlObjective(const std::vector<DmlTriplet>& triplets,
                    const std::array<Eigen::Matrix4d, 3>& metrics, double mu,
                    int* violations = nullptr);

/// Learns the three matrices from `triplets`, starting from `init` (identity when null).
DmlResult LearnMetric(const std::vector<DmlTriplet>& triplets, const DmlOptions& options,
                      const std::array<Eigen::Matrix4d, 3>* init = nullptr);

}  // namespace armeye
