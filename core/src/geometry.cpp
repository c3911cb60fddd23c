#include "armeye/core/geometry.hpp"

#include <cmath>
#include <sstream>

#include <Eigen/SVD>

namespace armeye {

Eigen::Matrix3d NearestRotation(const Eigen::Matrix3d& M) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

bool RigidFromRowMajor(const std::vector<double>& v, Eigen::Isometry3d* T, std::string* error) {
  auto fail = [&](const std::string& why) {
    if (error) *error = why;
    return false;
  };
  if (v.size() != 16) {
    return fail("expected 16 numbers (row-major 4x4), got " + std::to_string(v.size()));
  }
  for (double x : v)
    if (!std::isfinite(x)) return fail("contains a non-finite number");
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) M(r, c) = v[static_cast<std::size_t>(r * 4 + c)];
  if (M(3, 0) != 0.0 || M(3, 1) != 0.0 || M(3, 2) != 0.0 || M(3, 3) != 1.0) {
    std::ostringstream s;
    s << "last row must be 0 0 0 1, got " << M(3, 0) << " " << M(3, 1) << " " << M(3, 2) << " "
      << M(3, 3);
    return fail(s.str());
  }
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  const double dev = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (dev > kRotationOrthonormalityTolerance) {
    std::ostringstream s;
    s << "rotation is not orthonormal (max |R^T R - I| = " << dev << " > "
      << kRotationOrthonormalityTolerance << ")";
    return fail(s.str());
  }
  if (R.determinant() < 0.0) return fail("rotation is a reflection (det R < 0)");
  T->setIdentity();
  T->linear() = NearestRotation(R);
  T->translation() = M.topRightCorner<3, 1>();
  return true;
}

std::vector<double> RowMajor(const Eigen::Isometry3d& T) {
  std::vector<double> v(16);
  const Eigen::Matrix4d M = T.matrix();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) v[static_cast<std::size_t>(r * 4 + c)] = M(r, c);
  v[12] = v[13] = v[14] = 0.0;
  v[15] = 1.0;
  return v;
}

}  // namespace armeye
