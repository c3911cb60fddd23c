#include "armeye/perception/depth_triangulation.hpp"

#include <cmath>

#include <Eigen/Dense>

namespace armeye {

std::optional<Eigen::Vector3d> TriangulateClosestApproach(const Eigen::Vector3d& v,
                                                          const Eigen::Vector3d& v_prime,
                                                          const Eigen::Vector3d& t_C,
                                                          double min_angle_rad) {
  const double nv = v.norm(), nvp = v_prime.norm();
  if (!(nv > 0.0) || !(nvp > 0.0)) return std::nullopt;
  const Eigen::Vector3d w = v.cross(v_prime);
  // |v x v'| = |v||v'| sin(angle).
  if (!(w.norm() > std::sin(min_angle_rad) * nv * nvp)) return std::nullopt;
  Eigen::Matrix3d A;  // eq. 2.4, with the sign of eq. 2.2 (alpha v - beta v' + gamma w = t_C)
  A.col(0) = v;
  A.col(1) = -v_prime;
  A.col(2) = w;
  // eq. 2.3: (A^T A)^-1 A^T t_C; A is square and non-singular here, so this is A^-1 t_C.
  const Eigen::Vector3d abg = (A.transpose() * A).ldlt().solve(A.transpose() * t_C);
  if (!(abg[0] > 0.0) || !(abg[1] > 0.0)) return std::nullopt;
  return Eigen::Vector3d(abg[0] * v + 0.5 * abg[2] * w);  // eq. 2.5
}

}  // namespace armeye
