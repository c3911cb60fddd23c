// Internal: exact ray-primitive intersection, normals, support functions and inside tests in a
// primitive's local frame. A ray is o + t d with d not normalised, so t keeps the caller's
// parametrisation (for primary rays d_camera has z = 1 and t is the depth).
#pragma once

#include <cmath>
#include <limits>

#include <Eigen/Core>

#include "armeye/sim/scene.hpp"

namespace armeye::sim::detail {

inline constexpr double kInf = std::numeric_limits<double>::infinity();

/// Nearest t in (t_min, t_max) where the ray meets the primitive's surface, or kInf.
inline double IntersectLocal(Shape shape, const Eigen::Vector3d& s, const Eigen::Vector3d& o,
                             const Eigen::Vector3d& d, double t_min, double t_max) {
  auto accept = [&](double t) { return t > t_min && t < t_max; };
  switch (shape) {
    case Shape::kPlane: {
      if (d.z() == 0.0) return kInf;
      const double t = -o.z() / d.z();
      if (!accept(t)) return kInf;
      if (s.x() > 0.0 && std::abs(o.x() + t * d.x()) > 0.5 * s.x()) return kInf;
      if (s.y() > 0.0 && std::abs(o.y() + t * d.y()) > 0.5 * s.y()) return kInf;
      return t;
    }
    case Shape::kBox: {
      double t0 = -kInf, t1 = kInf;
      for (int i = 0; i < 3; ++i) {
        const double h = 0.5 * s[i];
        if (d[i] == 0.0) {
          if (std::abs(o[i]) > h) return kInf;
          continue;
        }
        const double inv = 1.0 / d[i];
        double a = (-h - o[i]) * inv, b = (h - o[i]) * inv;
        if (a > b) std::swap(a, b);
        t0 = std::max(t0, a);
        t1 = std::min(t1, b);
        if (t0 > t1) return kInf;
      }
      if (accept(t0)) return t0;
      if (accept(t1)) return t1;
      return kInf;
    }
    case Shape::kSphere:
    case Shape::kEllipsoid: {
      Eigen::Vector3d os = o, ds = d;
      if (shape == Shape::kSphere) {
        os /= s.x();
        ds /= s.x();
      } else {
        os = o.cwiseQuotient(s);
        ds = d.cwiseQuotient(s);
      }
      const double a = ds.squaredNorm(), b = os.dot(ds), c = os.squaredNorm() - 1.0;
      const double disc = b * b - a * c;
      if (disc < 0.0) return kInf;
      const double q = std::sqrt(disc);
      const double ta = (-b - q) / a;
      if (accept(ta)) return ta;
      const double tb = (-b + q) / a;
      return accept(tb) ? tb : kInf;
    }
    case Shape::kCylinder:
    case Shape::kCapsule: {
      const double r = s.x(), h = 0.5 * s.z();
      double best = kInf;
      const double a = d.x() * d.x() + d.y() * d.y();
      const double b = o.x() * d.x() + o.y() * d.y();
      const double c = o.x() * o.x() + o.y() * o.y() - r * r;
      if (a > 0.0) {
        const double disc = b * b - a * c;
        if (disc >= 0.0) {
          const double q = std::sqrt(disc);
          for (double t : {(-b - q) / a, (-b + q) / a}) {
            if (accept(t) && t < best && std::abs(o.z() + t * d.z()) <= h) {
              best = t;
              break;
            }
          }
        }
      }
      if (shape == Shape::kCylinder) {
        if (d.z() != 0.0) {
          for (double zc : {-h, h}) {
            const double t = (zc - o.z()) / d.z();
            if (!accept(t) || t >= best) continue;
            const double x = o.x() + t * d.x(), y = o.y() + t * d.y();
            if (x * x + y * y <= r * r) best = t;
          }
        }
      } else {
        for (double zc : {-h, h}) {
          const Eigen::Vector3d oc(o.x(), o.y(), o.z() - zc);
          const double aa = d.squaredNorm(), bb = oc.dot(d), cc = oc.squaredNorm() - r * r;
          const double disc = bb * bb - aa * cc;
          if (disc < 0.0) continue;
          const double q = std::sqrt(disc);
          for (double t : {(-bb - q) / aa, (-bb + q) / aa}) {
            if (accept(t) && t < best) {
              best = t;
              break;
            }
          }
        }
      }
      return best;
    }
  }
  return kInf;
}

/// Outward unit normal at a local surface point (planes: +z).
inline Eigen::Vector3d NormalLocal(Shape shape, const Eigen::Vector3d& s,
                                   const Eigen::Vector3d& p) {
  switch (shape) {
    case Shape::kPlane:
      return Eigen::Vector3d::UnitZ();
    case Shape::kBox: {
      int axis = 0;
      double best = -1.0;
      for (int i = 0; i < 3; ++i) {
        const double v = std::abs(p[i]) / (0.5 * s[i]);
        if (v > best) {
          best = v;
          axis = i;
        }
      }
      Eigen::Vector3d n = Eigen::Vector3d::Zero();
      n[axis] = p[axis] >= 0.0 ? 1.0 : -1.0;
      return n;
    }
    case Shape::kSphere:
      return p.normalized();
    case Shape::kEllipsoid:
      return p.cwiseQuotient(s.cwiseProduct(s)).normalized();
    case Shape::kCylinder: {
      const double h = 0.5 * s.z(), r = s.x();
      const double radial = std::hypot(p.x(), p.y());
      // Whichever surface the point is closer to (edges are measure zero).
      if (h - std::abs(p.z()) < r - radial) return {0.0, 0.0, p.z() >= 0.0 ? 1.0 : -1.0};
      return Eigen::Vector3d(p.x(), p.y(), 0.0) / std::max(radial, 1e-300);
    }
    case Shape::kCapsule: {
      const double h = 0.5 * s.z();
      const Eigen::Vector3d axis_point(0.0, 0.0, std::clamp(p.z(), -h, h));
      return (p - axis_point).normalized();
    }
  }
  return Eigen::Vector3d::UnitZ();
}

/// Half extents of the local axis-aligned bounding box (plane: infinite when unbounded).
inline Eigen::Vector3d LocalHalfExtents(Shape shape, const Eigen::Vector3d& s) {
  switch (shape) {
    case Shape::kPlane:
      return {s.x() > 0.0 ? 0.5 * s.x() : kInf, s.y() > 0.0 ? 0.5 * s.y() : kInf, 0.0};
    case Shape::kBox:
      return 0.5 * s;
    case Shape::kSphere:
      return Eigen::Vector3d::Constant(s.x());
    case Shape::kEllipsoid:
      return s;
    case Shape::kCylinder:
      return {s.x(), s.x(), 0.5 * s.z()};
    case Shape::kCapsule:
      return {s.x(), s.x(), 0.5 * s.z() + s.x()};
  }
  return Eigen::Vector3d::Constant(kInf);
}

/// max over the primitive of a_local . p (the support function), a_local a unit local direction.
inline double SupportLocal(Shape shape, const Eigen::Vector3d& s, const Eigen::Vector3d& a) {
  switch (shape) {
    case Shape::kPlane:
      return 0.5 * (s.x() * std::abs(a.x()) + s.y() * std::abs(a.y()));
    case Shape::kBox:
      return 0.5 * (s.x() * std::abs(a.x()) + s.y() * std::abs(a.y()) + s.z() * std::abs(a.z()));
    case Shape::kSphere:
      return s.x();
    case Shape::kEllipsoid:
      return s.cwiseProduct(a).norm();
    case Shape::kCylinder:
      return 0.5 * s.z() * std::abs(a.z()) + s.x() * std::hypot(a.x(), a.y());
    case Shape::kCapsule:
      return 0.5 * s.z() * std::abs(a.z()) + s.x();
  }
  return 0.0;
}

/// True when a local point is strictly inside the solid by more than eps_m (planes: never).
inline bool InsideLocal(Shape shape, const Eigen::Vector3d& s, const Eigen::Vector3d& p,
                        double eps_m) {
  switch (shape) {
    case Shape::kPlane:
      return false;
    case Shape::kBox:
      return (p.cwiseAbs() - (0.5 * s - Eigen::Vector3d::Constant(eps_m))).maxCoeff() < 0.0;
    case Shape::kSphere:
      return p.norm() < s.x() - eps_m;
    case Shape::kEllipsoid: {
      const Eigen::Vector3d shrunk = s - Eigen::Vector3d::Constant(eps_m);
      return shrunk.minCoeff() > 0.0 && p.cwiseQuotient(shrunk).squaredNorm() < 1.0;
    }
    case Shape::kCylinder:
      return std::hypot(p.x(), p.y()) < s.x() - eps_m && std::abs(p.z()) < 0.5 * s.z() - eps_m;
    case Shape::kCapsule: {
      const double h = 0.5 * s.z();
      const Eigen::Vector3d q(p.x(), p.y(), p.z() - std::clamp(p.z(), -h, h));
      return q.norm() < s.x() - eps_m;
    }
  }
  return false;
}

}  // namespace armeye::sim::detail
