// Rigid transforms and the checks the scan reader applies to them.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace armeye {

/// Largest |(R^T R - I)_ij| a rotation read from a file may have. The contract says 1e-6 in
/// spirit; the shared real data writes poses with 6 significant digits, which leaves up to 7.7e-6,
/// so files are checked at 1e-5 and the rotation is re-orthonormalised on load.
inline constexpr double kRotationOrthonormalityTolerance = 1e-5;

/// Builds a rigid transform from 16 row-major numbers. Returns false with a sentence in *error
/// when there are not 16, a value is not finite, the last row is not 0 0 0 1 or R is not a rotation
/// (orthonormal within kRotationOrthonormalityTolerance, det +1). The returned rotation is the
/// nearest exact rotation (SVD).
bool RigidFromRowMajor(const std::vector<double>& values, Eigen::Isometry3d* T, std::string* error);

/// The 16 row-major numbers of a transform.
std::vector<double> RowMajor(const Eigen::Isometry3d& T);

/// Nearest rotation matrix in the Frobenius sense (SVD, det +1).
Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& M);

}  // namespace armeye
