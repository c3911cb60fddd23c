// Two-ray triangulation at the closest approach of the rays (thesis eqs. 2.2-2.5).
//
// Input: a pixel ray of the reference camera C and the ray of the matching pixel in a second
// camera C', both in C's frame. Output: the midpoint of the shortest segment between the rays.
// Pure math, thread safe.
#pragma once

#include <optional>

#include <Eigen/Core>

namespace armeye {

/// The point of closest approach of the ray r = alpha v (through C's centre) and the ray
/// r' = t_C + beta v' (through C''s centre t_C), all in C's frame, metres: solves
/// alpha v - beta v' + gamma (v x v') = t_C (eq. 2.2) by least squares (eqs. 2.3-2.4) and returns
/// p_C = alpha v + (gamma / 2)(v x v'), the midpoint of the connecting segment (eq. 2.5; the
/// thesis prints beta / 2 there, a typo: the segment is gamma (v x v')).
/// Returns nullopt when the rays are closer to parallel than min_angle_rad (the system is
/// ill-conditioned) or when the point lies behind either camera (alpha <= 0 or beta <= 0).
/// v and v' need not be unit length.
std::optional<Eigen::Vector3d> TriangulateClosestApproach(const Eigen::Vector3d& v,
                                                          const Eigen::Vector3d& v_prime,
                                                          const Eigen::Vector3d& t_C,
                                                          double min_angle_rad = 1e-4);

}  // namespace armeye
