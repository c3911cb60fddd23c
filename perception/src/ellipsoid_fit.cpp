#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <Eigen/Dense>

#include "armeye/perception/ellipsoid.hpp"

namespace armeye {
namespace {

using Vec10 = Eigen::Matrix<double, 10, 1>;

// Invariants of eqs. C.3-C.5.
void Invariants(const Vec10& v, double* I, double* J, double* K) {
  const double a = v[0], b = v[1], c = v[2], f = v[3], g = v[4], h = v[5];
  *I = a + b + c;
  *J = a * b + b * c + a * c - f * f - g * g - h * h;
  Eigen::Matrix3d M;
  M << a, h, g, h, b, f, g, f, c;
  *K = M.determinant();
}

// Design row X of eq. C.10.
Vec10 Row(const Eigen::Vector3d& p) {
  Vec10 X;
  const double x = p.x(), y = p.y(), z = p.z();
  X << x * x, y * y, z * z, 2 * y * z, 2 * x * z, 2 * x * y, 2 * x, 2 * y, 2 * z, 1;
  return X;
}

// The fit of eq. C.14 for one k, in normalised coordinates: the eigenvector of the unique positive
// eigenvalue of S v = lambda C v, S = D^T D. With S = [S11 S12; S12' S22] (6 + 4 blocks) and v =
// [v1; v2], v2 = -S22^-1 S12' v1 and the 6x6 problem C1^-1 (S11 - S12 S22^-1 S12') v1 = lambda v1
// (Li and Griffiths 2004, section 3).
bool FitForK(const Eigen::Matrix<double, 10, 10>& S, double k, Vec10* out) {
  const Eigen::Matrix<double, 6, 6> S11 = S.topLeftCorner<6, 6>();
  const Eigen::Matrix<double, 6, 4> S12 = S.topRightCorner<6, 4>();
  const Eigen::Matrix4d S22 = S.bottomRightCorner<4, 4>();
  Eigen::FullPivLU<Eigen::Matrix4d> lu(S22);
  if (!lu.isInvertible()) return false;
  const Eigen::Matrix<double, 4, 6> T = -lu.solve(S12.transpose());
  const Eigen::Matrix<double, 6, 6> M = S11 + S12 * T;
  Eigen::Matrix<double, 6, 6> C1 = Eigen::Matrix<double, 6, 6>::Zero();  // eq. C.13
  const double o = k / 2.0 - 1.0;
  C1.topLeftCorner<3, 3>() << -1, o, o, o, -1, o, o, o, -1;
  C1(3, 3) = C1(4, 4) = C1(5, 5) = -k;
  Eigen::EigenSolver<Eigen::Matrix<double, 6, 6>> es(C1.inverse() * M);
  if (es.info() != Eigen::Success) return false;
  int best = -1;
  double best_val = 0;
  for (int i = 0; i < 6; ++i) {
    const std::complex<double> l = es.eigenvalues()[i];
    if (std::abs(l.imag()) > 1e-9 * (1 + std::abs(l.real()))) continue;
    if (l.real() > best_val) {
      best_val = l.real();
      best = i;
    }
  }
  if (best < 0) return false;
  const Eigen::Matrix<double, 6, 1> v1 = es.eigenvectors().col(best).real();
  out->head<6>() = v1;
  out->tail<4>() = T * v1;
  return out->allFinite() && out->norm() > 0;
}

}  // namespace

bool EllipsoidFitOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* m) {
    if (error) *error = std::string("ellipsoid fit: ") + m;
    return false;
  };
  if (!(k_min >= 4.0)) return fail("k_min must be >= 4 (eq. C.9)");
  if (!(k_max >= k_min) || !std::isfinite(k_max)) return fail("k_max must be >= k_min");
  if (!(k_step > 0)) return fail("k_step must be positive");
  if (min_points < 9) return fail("min_points must be >= 9");
  return true;
}

bool IsEllipsoid(const Vec10& v) {
  double I = 0, J = 0, K = 0;
  Invariants(v, &I, &J, &K);
  return J > 0 && I * K > 0;  // eq. C.6
}

double Ellipsoid::Algebraic(const Eigen::Vector3d& p) const {
  return Row(p).dot(v);
}

Ellipsoid FitEllipsoid(const std::vector<Eigen::Vector3d>& points, const EllipsoidFitOptions& o) {
  std::string error;
  if (!o.IsValid(&error)) throw std::invalid_argument(error);
  Ellipsoid e;
  if (static_cast<int>(points.size()) < o.min_points) return e;
  // Centre and scale so the design matrix is well conditioned.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  double rms = 0;
  for (const auto& p : points) rms += (p - mean).squaredNorm();
  rms = std::sqrt(rms / static_cast<double>(points.size()));
  if (!(rms > 0) || !std::isfinite(rms)) return e;
  const double s = 1.0 / rms;
  Eigen::Matrix<double, 10, 10> S = Eigen::Matrix<double, 10, 10>::Zero();
  for (const auto& p : points) {
    const Vec10 X = Row((p - mean) * s);
    S.selfadjointView<Eigen::Lower>().rankUpdate(X);
  }
  S = S.selfadjointView<Eigen::Lower>();
  // Search over k from k_max down (appendix C): the largest k whose solution is an ellipsoid.
  Vec10 vn;
  bool found = false;
  for (double k = o.k_max; k >= o.k_min - 1e-9; k -= o.k_step) {
    ++e.tried;
    Vec10 cand;
    if (FitForK(S, k, &cand) && IsEllipsoid(cand)) {
      vn = cand;
      e.k = k;
      found = true;
      break;
    }
  }
  if (!found) return e;
  // Back to the original coordinates: F(p) = Fn(s (p - mean)). With A the 3x3 form, b the linear
  // part and d the constant of the normalised quadric, q = s (p - m):
  // q'A q + 2 b'q + d = s^2 p'A p + 2 (s b - s^2 A m)'p + (s^2 m'A m - 2 s b'm + d).
  Eigen::Matrix3d A;
  A << vn[0], vn[5], vn[4], vn[5], vn[1], vn[3], vn[4], vn[3], vn[2];
  const Eigen::Vector3d b(vn[6], vn[7], vn[8]);
  const double d = vn[9];
  const Eigen::Matrix3d A2 = s * s * A;
  const Eigen::Vector3d b2 = s * b - A2 * mean;
  const double d2 = mean.dot(A2 * mean) - 2 * s * b.dot(mean) + d;
  // Sign: A positive definite, so F < 0 inside (eq. C.6 makes A definite; I K > 0 picks the
  // sign the trace has).
  const double sign = A2.trace() > 0 ? 1.0 : -1.0;
  e.v << A2(0, 0), A2(1, 1), A2(2, 2), A2(1, 2), A2(0, 2), A2(0, 1), b2[0], b2[1], b2[2], d2;
  e.v *= sign / e.v.norm();
  Eigen::Matrix3d Af;
  Af << e.v[0], e.v[5], e.v[4], e.v[5], e.v[1], e.v[3], e.v[4], e.v[3], e.v[2];
  const Eigen::Vector3d bf(e.v[6], e.v[7], e.v[8]);
  e.center_m = -Af.ldlt().solve(bf);
  const double r = e.center_m.dot(Af * e.center_m) - e.v[9];  // (p-c)'A(p-c) = r
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(Af);
  if (!(r > 0) || es.eigenvalues().minCoeff() <= 0) return e;  // empty (imaginary) ellipsoid
  e.axes = es.eigenvectors();
  for (int i = 0; i < 3; ++i) e.radii_m[i] = std::sqrt(r / es.eigenvalues()[i]);
  // Eigenvalues ascend, so radii descend: reverse to ascending radii.
  e.radii_m = Eigen::Vector3d(e.radii_m[2], e.radii_m[1], e.radii_m[0]);
  e.axes = Eigen::Matrix3d(e.axes.rowwise().reverse());
  e.valid = true;
  return e;
}

}  // namespace armeye
