// Synthetic posed-image scans with exact depth, for the depth tests and benchmark (not part of
// the library's interface): textured planar patches ray-cast from any camera poses.
#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "armeye/core/scan.hpp"

namespace armeye::depth_testing {

/// A planar rectangle in the base frame: points origin + a e1 + b e2 with |a| <= half_u_m,
/// |b| <= half_v_m (e1, e2 orthonormal), textured with smooth value noise of cell size cell_m
/// (a random-dot projector pattern or a fine natural texture).
struct Patch {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d e1 = Eigen::Vector3d::UnitX();
  Eigen::Vector3d e2 = Eigen::Vector3d::UnitY();
  double half_u_m = 1e3;
  double half_v_m = 1e3;
  double cell_m = 0.003;
  std::uint32_t seed = 1;
  /// > 0: a checkerboard of this square size (metres) with a faint noise texture on top, the
  /// repetitive pattern that makes large image motions ambiguous to a tracker.
  double checker_m = 0.0;
  /// > 0: a central rectangle |a| <= flat_half_u_m, |b| <= flat_half_v_m of uniform intensity
  /// (an untextured face inside a textured frame).
  double flat_half_u_m = 0.0;
  double flat_half_v_m = 0.0;
};

inline double LatticeValue(std::int64_t i, std::int64_t j, std::uint32_t seed) {
  std::uint64_t h = static_cast<std::uint64_t>(i) * 0x9E3779B97F4A7C15ull ^
                    static_cast<std::uint64_t>(j) * 0xC2B2AE3D27D4EB4Full ^
                    seed * 0x165667B19E3779F9ull;
  h ^= h >> 29;
  h *= 0xBF58476D1CE4E5B9ull;
  h ^= h >> 32;
  return static_cast<double>(h & 0xFFFF) / 65535.0;
}

/// Smooth value noise in [0, 1].
inline double Texture(double u, double v, std::uint32_t seed) {
  const double fu = std::floor(u), fv = std::floor(v);
  const double su = u - fu, sv = v - fv;
  const double wu = su * su * (3 - 2 * su), wv = sv * sv * (3 - 2 * sv);
  const auto i = static_cast<std::int64_t>(fu), j = static_cast<std::int64_t>(fv);
  const double a = LatticeValue(i, j, seed), b = LatticeValue(i + 1, j, seed);
  const double c = LatticeValue(i, j + 1, seed), d = LatticeValue(i + 1, j + 1, seed);
  return (a * (1 - wu) + b * wu) * (1 - wv) + (c * (1 - wu) + d * wu) * wv;
}

/// Nearest hit of a base-frame ray (origin o, direction d) with the patches; returns the ray
/// parameter (inf when none) and the intensity there.
inline double CastRay(const std::vector<Patch>& patches, const Eigen::Vector3d& o,
                      const Eigen::Vector3d& d, double* intensity) {
  double best = std::numeric_limits<double>::infinity();
  for (const Patch& p : patches) {
    const Eigen::Vector3d n = p.e1.cross(p.e2);
    const double den = n.dot(d);
    if (std::abs(den) < 1e-12) continue;
    const double t = n.dot(p.origin - o) / den;
    if (!(t > 0.0) || t >= best) continue;
    const Eigen::Vector3d q = o + t * d - p.origin;
    const double a = q.dot(p.e1), b = q.dot(p.e2);
    if (std::abs(a) > p.half_u_m || std::abs(b) > p.half_v_m) continue;
    best = t;
    // Two octaves so that the pattern is rich at several scales.
    *intensity = 0.65 * Texture(a / p.cell_m, b / p.cell_m, p.seed) +
                 0.35 * Texture(a / (0.37 * p.cell_m), b / (0.37 * p.cell_m), p.seed + 7);
    if (p.checker_m > 0.0) {
      const auto parity = static_cast<std::int64_t>(std::floor(a / p.checker_m)) +
                          static_cast<std::int64_t>(std::floor(b / p.checker_m));
      *intensity = ((parity & 1) ? 0.85 : 0.15) + 0.12 * (*intensity - 0.5);
    }
    if (std::abs(a) <= p.flat_half_u_m && std::abs(b) <= p.flat_half_v_m) *intensity = 0.5;
  }
  return best;
}

/// Renders one 8-bit frame (2x2 supersampled, Gaussian noise of noise_gray) and its exact depth
/// (CV_32F, NaN where no patch is hit).
inline void RenderFrame(const std::vector<Patch>& patches, const PinholeCamera& cam,
                        const Eigen::Isometry3d& T_base_camera, double noise_gray,
                        std::uint32_t seed, cv::Mat* image, cv::Mat* depth_m) {
  *image = cv::Mat(cam.height, cam.width, CV_8U);
  *depth_m = cv::Mat(cam.height, cam.width, CV_32F);
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_gray);
  const Eigen::Matrix3d R = T_base_camera.linear();
  const Eigen::Vector3d o = T_base_camera.translation();
  for (int v = 0; v < cam.height; ++v)
    for (int u = 0; u < cam.width; ++u) {
      double sum = 0.0;
      int hits = 0;
      for (int s = 0; s < 4; ++s) {
        const double du = (s & 1) ? 0.25 : -0.25, dv = (s & 2) ? 0.25 : -0.25;
        const Eigen::Vector3d ray((u + du - cam.cx) / cam.fx, (v + dv - cam.cy) / cam.fy, 1.0);
        double intensity = 0.0;
        if (std::isfinite(CastRay(patches, o, R * ray, &intensity))) {
          sum += intensity;
          ++hits;
        }
      }
      const Eigen::Vector3d ray((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, 1.0);
      double unused = 0.0;
      const double t = CastRay(patches, o, R * ray, &unused);
      depth_m->at<float>(v, u) =
          std::isfinite(t) ? static_cast<float>(t) : std::numeric_limits<float>::quiet_NaN();
      const double g = 30.0 + 190.0 * (hits ? sum / hits : 0.2) + noise(rng);
      image->at<std::uint8_t>(v, u) = cv::saturate_cast<std::uint8_t>(g);
    }
}

/// A scan of the patches seen from the given camera-to-base poses (exact gt depth per frame).
inline Scan RenderScan(const std::vector<Patch>& patches, const PinholeCamera& cam,
                       const std::vector<Eigen::Isometry3d>& T_base_camera, int reference,
                       double noise_gray = 1.0) {
  Scan scan;
  scan.name = "synthetic";
  scan.source = "armeye depth_testing";
  scan.depth_unit_m = 0.0001;
  scan.camera = cam;
  scan.reference = reference;
  for (std::size_t i = 0; i < T_base_camera.size(); ++i) {
    ScanFrame f;
    f.T_base_camera = T_base_camera[i];
    RenderFrame(patches, cam, T_base_camera[i], noise_gray, 100 + static_cast<std::uint32_t>(i),
                &f.image, &f.gt_depth_m);
    scan.frames.push_back(f);
  }
  return scan;
}

/// The arm's trajectory: n poses 1 cm (spacing_m) apart along the reference camera's x axis,
/// reference in the middle; the reference camera at T_base_ref.
inline std::vector<Eigen::Isometry3d> LinePoses(int n, double spacing_m,
                                                const Eigen::Isometry3d& T_base_ref) {
  std::vector<Eigen::Isometry3d> poses;
  for (int i = 0; i < n; ++i) {
    Eigen::Isometry3d T = T_base_ref;
    T.translate(Eigen::Vector3d((i - n / 2) * spacing_m, 0.0, 0.0));
    poses.push_back(T);
  }
  return poses;
}

/// A camera like the thesis' Basler A601f with a 16 mm lens, scaled by `scale`.
inline PinholeCamera ThesisCamera(double scale = 1.0) {
  PinholeCamera c;
  c.width = 656;
  c.height = 491;
  c.fx = c.fy = 1616.0;
  c.cx = 327.5;
  c.cy = 245.0;
  return scale == 1.0 ? c : c.Scaled(scale);
}

/// A fronto-parallel patch at depth z_m in front of a camera at the base origin looking along +z.
inline Patch FrontoParallel(double z_m, double cell_m = 0.003, std::uint32_t seed = 1) {
  Patch p;
  p.origin = Eigen::Vector3d(0.0, 0.0, z_m);
  p.cell_m = cell_m;
  p.seed = seed;
  return p;
}

}  // namespace armeye::depth_testing
