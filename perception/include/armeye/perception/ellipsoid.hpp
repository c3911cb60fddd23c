// Least-squares ellipsoid fitting (Li and Griffiths 2004; thesis appendix C, eqs. C.1-C.14) and
// the algebraic distance of eq. 4.5.
//
// The quadric F(v, p) = a x^2 + b y^2 + c z^2 + 2 f yz + 2 g xz + 2 h xy + 2 p x + 2 q y + 2 r z
// + d is fitted to points by minimising |D v|^2 under k J - I^2 = 1 (eq. C.9), solved as the
// eigenvector of the unique positive eigenvalue of D^T D v = lambda C v (eq. C.14); the search
// over k starts at k_max and steps down by k_step to k_min = 4 until the solution is an ellipsoid
// (J > 0, I K > 0, eq. C.6). Points are centred and scaled before fitting (the returned v is in
// the original coordinates).
//
// Inputs: 3-D points (any frame, metres). Output: Ellipsoid. Pure computation, thread-safe.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace armeye {

struct EllipsoidFitOptions {
  double k_min = 4.0;   ///< eq. C.8: k = 4 always gives an ellipsoid when one fits
  double k_max = 40.0;  ///< start of the search (larger k admits flatter / longer ellipsoids)
  double k_step = 2.0;  ///< delta k of appendix C
  int min_points = 10;  ///< at least 9 are needed for the 10 parameters up to scale

  bool IsValid(std::string* error) const;
};

struct Ellipsoid {
  bool valid = false;  ///< an ellipsoid (eq. C.6) was found for some k in the range
  Eigen::Matrix<double, 10, 1> v = Eigen::Matrix<double, 10, 1>::Zero();  ///< [a b c f g h p q r d]
  double k = 0.0;  ///< the k of the accepted solution
  Eigen::Vector3d center_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d radii_m = Eigen::Vector3d::Zero();   ///< semi-axes, ascending
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();  ///< columns = directions of radii_m
  int tried = 0;                                       ///< values of k tried

  /// Algebraic distance F(v, p) of eq. 4.5 (with v scaled so that F < 0 inside).
  double Algebraic(const Eigen::Vector3d& p) const;
};

/// Invariants of eqs. C.3-C.5 and the ellipsoid test of eq. C.6 for a parameter vector.
bool IsEllipsoid(const Eigen::Matrix<double, 10, 1>& v);

/// Fits an ellipsoid to `points` with the search over k (appendix C). valid = false when there are
/// too few points or no k in [k_min, k_max] gives an ellipsoid. Throws std::invalid_argument for
/// invalid options.
Ellipsoid FitEllipsoid(const std::vector<Eigen::Vector3d>& points,
                       const EllipsoidFitOptions& options = {});

}  // namespace armeye
