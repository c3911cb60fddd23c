#include "armeye/perception/handle_eval.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <vector>

#include <Eigen/Geometry>

namespace armeye {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct Plane {
  Eigen::Vector3d n;  ///< outward unit normal
  double d;           ///< the face is {x : n . x = d}; inside is n . x <= d
};

struct Face {
  Plane plane;
  std::vector<Eigen::Vector3d> polygon;  ///< counter-clockwise seen from outside
};

// The 6 faces of a box, in coordinates relative to `origin`.
std::array<Face, 6> Faces(const OrientedBox& b, const Eigen::Vector3d& origin) {
  std::array<Face, 6> faces;
  const Eigen::Vector3d c = b.center_m - origin;
  const Eigen::Vector3d h = 0.5 * b.size_m;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d ak = b.axes.row(k).transpose();
    const Eigen::Vector3d u = b.axes.row((k + 1) % 3).transpose() * h((k + 1) % 3);
    const Eigen::Vector3d v = b.axes.row((k + 2) % 3).transpose() * h((k + 2) % 3);
    for (int s = 0; s < 2; ++s) {
      const double sign = s == 0 ? 1.0 : -1.0;
      Face& f = faces[static_cast<std::size_t>(2 * k + s)];
      const Eigen::Vector3d n = sign * ak;
      const Eigen::Vector3d fc = c + n * h(k);
      f.plane = {n, n.dot(fc)};
      // u x v = +a_k for right-handed axes; reverse the order on the negative face.
      if (s == 0) {
        f.polygon = {fc - u - v, fc + u - v, fc + u + v, fc - u + v};
      } else {
        f.polygon = {fc - u - v, fc - u + v, fc + u + v, fc + u - v};
      }
    }
  }
  return faces;
}

// Sutherland-Hodgman: the part of a convex polygon with n . x <= d.
std::vector<Eigen::Vector3d> Clip(const std::vector<Eigen::Vector3d>& poly, const Plane& p,
                                  double eps) {
  std::vector<Eigen::Vector3d> out;
  const std::size_t m = poly.size();
  for (std::size_t i = 0; i < m; ++i) {
    const Eigen::Vector3d& a = poly[i];
    const Eigen::Vector3d& b = poly[(i + 1) % m];
    const double da = p.n.dot(a) - p.d, db = p.n.dot(b) - p.d;
    const bool ina = da <= eps, inb = db <= eps;
    if (ina) out.push_back(a);
    if (ina != inb && std::fabs(da - db) > 0) {
      const double t = da / (da - db);
      if (t > 0.0 && t < 1.0) out.push_back(a + t * (b - a));
    }
  }
  return out;
}

// Integral of n . x over the polygon: (n . x0) * area.
double FluxThrough(const std::vector<Eigen::Vector3d>& poly, const Eigen::Vector3d& n) {
  if (poly.size() < 3) return 0.0;
  Eigen::Vector3d twice_area = Eigen::Vector3d::Zero();
  for (std::size_t i = 1; i + 1 < poly.size(); ++i)
    twice_area += (poly[i] - poly[0]).cross(poly[i + 1] - poly[0]);
  return n.dot(poly[0]) * 0.5 * std::fabs(twice_area.dot(n));
}

Eigen::Vector3d Axis(const OrientedBox& b, int k) {
  return b.axes.row(k).transpose();
}

}  // namespace

double OrientedBoxIntersectionVolume(const OrientedBox& a, const OrientedBox& b) {
  if (a.Volume() <= 0.0 || b.Volume() <= 0.0) return 0.0;
  const Eigen::Vector3d origin = a.center_m;
  const std::array<Face, 6> fa = Faces(a, origin), fb = Faces(b, origin);
  const double scale =
      std::max(a.size_m.maxCoeff(), b.size_m.maxCoeff()) + (b.center_m - a.center_m).norm();
  const double eps = 1e-12 * scale;
  auto coplanar = [&](const Plane& p, const Plane& q) {
    return p.n.dot(q.n) > 1.0 - 1e-12 && std::fabs(p.d - q.d) <= 1e-9 * scale;
  };
  double flux = 0.0;
  for (const Face& f : fa) {
    std::vector<Eigen::Vector3d> poly = f.polygon;
    for (const Face& g : fb) poly = Clip(poly, g.plane, eps);
    flux += FluxThrough(poly, f.plane.n);
  }
  for (const Face& f : fb) {
    // A face of b lying on a face of a with the same orientation was counted with a's face.
    if (std::any_of(fa.begin(), fa.end(),
                    [&](const Face& g) { return coplanar(f.plane, g.plane); }))
      continue;
    std::vector<Eigen::Vector3d> poly = f.polygon;
    for (const Face& g : fa) poly = Clip(poly, g.plane, eps);
    flux += FluxThrough(poly, f.plane.n);
  }
  return std::max(0.0, flux / 3.0);
}

double OrientedBoxIoU(const OrientedBox& a, const OrientedBox& b) {
  const double inter = OrientedBoxIntersectionVolume(a, b);
  const double uni = a.Volume() + b.Volume() - inter;
  return uni > 0.0 ? std::clamp(inter / uni, 0.0, 1.0) : 0.0;
}

bool HandleErrorOptions::IsValid(std::string* error) const {
  if (!(protrusion_tolerance_m >= 0.0) || !std::isfinite(protrusion_tolerance_m)) {
    if (error) *error = "protrusion_tolerance_m must be non-negative";
    return false;
  }
  if (!(misalignment_tolerance_deg >= 0.0) || !std::isfinite(misalignment_tolerance_deg)) {
    if (error) *error = "misalignment_tolerance_deg must be non-negative";
    return false;
  }
  return true;
}

std::string HandleErrors::Types() const {
  std::string s;
  if (larger) s += 'L';
  if (front) s += 'F';
  if (side) s += 'S';
  if (misaligned) s += 'M';
  return s;
}

HandleErrors CompareHandleBoxes(const OrientedBox& truth, const OrientedBox& est,
                                const Eigen::Vector3d& estimated_door_normal,
                                const HandleErrorOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("CompareHandleBoxes: " + why);
  HandleErrors e;
  e.center_error_m = (est.center_m - truth.center_m).norm();
  for (int k = 0; k < 3; ++k) {
    int best = 0;
    double best_dot = -1.0;
    for (int j = 0; j < 3; ++j) {
      const double dot = std::fabs(Axis(truth, k).dot(Axis(est, j)));
      if (dot > best_dot) {
        best_dot = dot;
        best = j;
      }
    }
    e.size_error_m(k) = est.size_m(best) - truth.size_m(k);
  }
  e.iou = OrientedBoxIoU(truth, est);
  const Eigen::Vector3d n_est = estimated_door_normal.normalized();
  const double c = std::clamp(n_est.dot(Axis(truth, 2)), -1.0, 1.0);
  e.normal_error_deg = std::acos(c) * 180.0 / kPi;

  // Protrusions of the true box through the estimate's faces, in the estimate's frame.
  e.front_protrusion_m = -INFINITY;
  e.side_protrusion_m = -INFINITY;
  for (const Eigen::Vector3d& corner : truth.Corners()) {
    const Eigen::Vector3d local = est.axes * (corner - est.center_m);
    e.front_protrusion_m = std::max(e.front_protrusion_m, local.z() - 0.5 * est.size_m.z());
    for (int k = 0; k < 2; ++k)
      e.side_protrusion_m =
          std::max(e.side_protrusion_m, std::fabs(local(k)) - 0.5 * est.size_m(k));
  }
  // How far the estimate reaches beyond the true box, in the true box's frame.
  e.excess_m = -INFINITY;
  for (const Eigen::Vector3d& corner : est.Corners()) {
    const Eigen::Vector3d local = truth.axes * (corner - truth.center_m);
    for (int k = 0; k < 3; ++k)
      e.excess_m = std::max(e.excess_m, std::fabs(local(k)) - 0.5 * truth.size_m(k));
  }
  const double tol = options.protrusion_tolerance_m;
  e.larger = e.excess_m > tol;
  e.front = e.front_protrusion_m > tol;
  e.side = e.side_protrusion_m > tol;
  e.misaligned = e.normal_error_deg > options.misalignment_tolerance_deg;
  return e;
}

}  // namespace armeye
