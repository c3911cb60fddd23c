// Test fixture (header-only, tests only): exact ray-cast depth of a small door scene built from a
// door plane, boxes and spheres, with the true handle box. It stands in for the simulator in unit
// and CLI tests; it is not a renderer (no images, no shading beyond a pattern for the overlay).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "armeye/core/camera.hpp"
#include "armeye/core/cloud.hpp"

namespace armeye::test_scene {

struct SceneBox {
  Eigen::Vector3d center_m;
  Eigen::Matrix3d axes;  ///< rows
  Eigen::Vector3d half_m;
  bool handle = false;
};

struct SceneSphere {
  Eigen::Vector3d center_m;
  double radius_m;
  bool handle = false;
};

/// A vertical door plane facing the camera, primitives on it, and a camera looking at it.
struct DoorScene {
  PinholeCamera camera;
  Eigen::Isometry3d T_base_camera = Eigen::Isometry3d::Identity();
  Eigen::Vector3d door_normal = Eigen::Vector3d::UnitX();  ///< horizontal, toward the camera
  Eigen::Vector3d door_point = Eigen::Vector3d::Zero();
  std::vector<SceneBox> boxes;
  std::vector<SceneSphere> spheres;
  double handle_angle_rad = 0.0;  ///< in-plane angle of the handle's long axis from horizontal

  Eigen::Vector3d Across() const { return Eigen::Vector3d::UnitZ().cross(door_normal); }
  Eigen::Vector3d Up() const { return Eigen::Vector3d::UnitZ(); }
  /// Rows across, up, normal: a box aligned with the door.
  Eigen::Matrix3d DoorAxes(double in_plane_angle_rad = 0.0) const {
    const Eigen::Vector3d a = Across(), u = Up();
    const double c = std::cos(in_plane_angle_rad), s = std::sin(in_plane_angle_rad);
    Eigen::Matrix3d m;
    m.row(0) = (c * a + s * u).transpose();
    m.row(1) = (-s * a + c * u).transpose();
    m.row(2) = door_normal.transpose();
    return m;
  }
  /// A point given in door coordinates (across, up, out from the door) around `door_point`.
  Eigen::Vector3d OnDoor(double across_m, double up_m, double out_m) const {
    return door_point + across_m * Across() + up_m * Up() + out_m * door_normal;
  }

  /// Depth (CV_32F, metres, NaN = nothing hit) by exact ray casting; optional Gaussian noise.
  cv::Mat RenderDepth(double noise_sigma_m = 0.0, unsigned seed = 1) const {
    cv::Mat depth(camera.height, camera.width, CV_32F);
    const Eigen::Matrix3d R = T_base_camera.linear();
    const Eigen::Vector3d o = T_base_camera.translation();
    std::mt19937 rng(seed);
    std::normal_distribution<double> noise(0.0, noise_sigma_m);
    for (int v = 0; v < camera.height; ++v) {
      for (int u = 0; u < camera.width; ++u) {
        const Eigen::Vector3d ray_c = camera.UnprojectRay(Eigen::Vector2d(u, v));  // z = 1
        const Eigen::Vector3d d = R * ray_c;
        double t = std::numeric_limits<double>::infinity();
        const double denom = door_normal.dot(d);
        if (denom < -1e-12) {
          const double tp = door_normal.dot(door_point - o) / denom;
          if (tp > 0) t = tp;
        }
        for (const SceneBox& b : boxes) t = std::min(t, HitBox(b, o, d));
        for (const SceneSphere& s : spheres) t = std::min(t, HitSphere(s, o, d));
        float z = std::isfinite(t) ? static_cast<float>(t) : NAN;
        if (std::isfinite(z) && noise_sigma_m > 0) z += static_cast<float>(noise(rng));
        depth.at<float>(v, u) = z;  // t along a z = 1 ray is the depth
      }
    }
    return depth;
  }

  /// The tight box of the handle primitives, axes (long, second, normal) as gt/handle.json.
  OrientedBox HandleTruth() const {
    OrientedBox box;
    box.axes = DoorAxes(handle_angle_rad);
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
    for (const SceneBox& b : boxes) {
      if (!b.handle) continue;
      for (int i = 0; i < 8; ++i) {
        const Eigen::Vector3d s((i & 1) ? 1 : -1, (i & 2) ? 1 : -1, (i & 4) ? 1 : -1);
        const Eigen::Vector3d c = b.center_m + b.axes.transpose() * s.cwiseProduct(b.half_m);
        lo = lo.cwiseMin(box.axes * c);
        hi = hi.cwiseMax(box.axes * c);
      }
    }
    for (const SceneSphere& s : spheres) {
      if (!s.handle) continue;
      lo = lo.cwiseMin((box.axes * s.center_m - Eigen::Vector3d::Constant(s.radius_m)).eval());
      hi = hi.cwiseMax((box.axes * s.center_m + Eigen::Vector3d::Constant(s.radius_m)).eval());
    }
    box.size_m = hi - lo;
    box.center_m = box.axes.transpose() * (0.5 * (lo + hi));
    return box;
  }

  /// A gray image with a checker on the door so the overlay has something to show.
  cv::Mat RenderImage() const {
    cv::Mat img(camera.height, camera.width, CV_8U);
    for (int v = 0; v < camera.height; ++v)
      for (int u = 0; u < camera.width; ++u)
        img.at<std::uint8_t>(v, u) = static_cast<std::uint8_t>(((u / 16 + v / 16) % 2) ? 170 : 110);
    return img;
  }

 private:
  static double HitBox(const SceneBox& b, const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
    const Eigen::Vector3d lo = b.axes * (o - b.center_m), ld = b.axes * d;
    double t0 = -INFINITY, t1 = INFINITY;
    for (int k = 0; k < 3; ++k) {
      if (std::fabs(ld(k)) < 1e-15) {
        if (std::fabs(lo(k)) > b.half_m(k)) return INFINITY;
        continue;
      }
      double a = (-b.half_m(k) - lo(k)) / ld(k), c = (b.half_m(k) - lo(k)) / ld(k);
      if (a > c) std::swap(a, c);
      t0 = std::max(t0, a);
      t1 = std::min(t1, c);
    }
    if (t0 > t1 || t1 <= 0) return INFINITY;
    return t0 > 0 ? t0 : INFINITY;
  }
  static double HitSphere(const SceneSphere& s, const Eigen::Vector3d& o,
                          const Eigen::Vector3d& d) {
    const Eigen::Vector3d oc = o - s.center_m;
    const double a = d.squaredNorm(), b = oc.dot(d), c = oc.squaredNorm() - s.radius_m * s.radius_m;
    const double disc = b * b - a * c;
    if (disc < 0) return INFINITY;
    const double t = (-b - std::sqrt(disc)) / a;
    return t > 0 ? t : INFINITY;
  }
};

struct DoorSceneParams {
  int width = 328;
  int height = 246;
  double fx = 808.0;  ///< the thesis' 1616 px at half resolution
  double distance_m = 0.5;
  double door_yaw_rad = 0.3;     ///< door normal direction in the base x-y plane
  double camera_yaw_rad = 0.03;  ///< camera looks slightly off the door normal
  bool lever = true;             ///< lever (bar + neck + rose) or spherical knob
  double handle_angle_rad = 0.0;
  bool wall_edge = true;  ///< a protruding wall strip through the whole view on the right
};

/// The thesis' setting at half resolution: a camera 0.5 m in front of a door, a handle in the
/// middle of the view (0.2 x 0.15 m at the door), a wall edge protruding 4 cm on the right.
inline DoorScene MakeDoorScene(const DoorSceneParams& p = {}) {
  DoorScene s;
  s.camera.width = p.width;
  s.camera.height = p.height;
  s.camera.fx = s.camera.fy = p.fx;
  s.camera.cx = (p.width - 1) / 2.0;
  s.camera.cy = (p.height - 1) / 2.0;
  s.door_normal = Eigen::Vector3d(std::cos(p.door_yaw_rad), std::sin(p.door_yaw_rad), 0.0);
  s.door_point = Eigen::Vector3d(0.8, 0.3, 1.0);
  s.handle_angle_rad = p.handle_angle_rad;
  // Camera: forward = -normal turned by camera_yaw, x right, y down.
  const Eigen::Vector3d fwd =
      Eigen::AngleAxisd(p.camera_yaw_rad, Eigen::Vector3d::UnitZ()) * (-s.door_normal);
  const Eigen::Vector3d down = -Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d right = down.cross(fwd);
  Eigen::Matrix3d R;
  R.col(0) = right;
  R.col(1) = down;
  R.col(2) = fwd;
  s.T_base_camera.linear() = R;
  s.T_base_camera.translation() = s.door_point - fwd * p.distance_m;
  if (p.lever) {
    const Eigen::Matrix3d A = s.DoorAxes(p.handle_angle_rad);
    const Eigen::Vector3d la = A.row(0).transpose();
    // Rose 5 x 5 cm, 1 cm thick; neck 1.6 cm square out to 6 cm; bar 12 x 2 x 1.6 cm.
    s.boxes.push_back({s.OnDoor(-0.045, 0, 0.005), s.DoorAxes(), {0.025, 0.025, 0.005}, true});
    s.boxes.push_back({s.OnDoor(-0.045, 0, 0.035), s.DoorAxes(), {0.008, 0.008, 0.025}, true});
    s.boxes.push_back({s.OnDoor(-0.045, 0, 0.06) + la * 0.045, A, {0.06, 0.01, 0.008}, true});
  } else {
    s.boxes.push_back({s.OnDoor(0, 0, 0.005), s.DoorAxes(), {0.03, 0.03, 0.005}, true});
    s.boxes.push_back({s.OnDoor(0, 0, 0.025), s.DoorAxes(), {0.007, 0.007, 0.015}, true});
    s.spheres.push_back({s.OnDoor(0, 0, 0.055), 0.025, true});
  }
  if (p.wall_edge) {
    // A wall strip 4 cm in front of the door from 7.5 cm right of the view centre outward.
    s.boxes.push_back({s.OnDoor(0.175, 0, 0.02), s.DoorAxes(), {0.1, 2.0, 0.02}, false});
  }
  return s;
}

}  // namespace armeye::test_scene
