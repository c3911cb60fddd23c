// Internal: stateless hashing, value noise and the procedural textures, environment and
// projector pattern. Everything is a pure function of its arguments (thread-safe, seeded).
#pragma once

#include <cmath>
#include <cstdint>

#include <Eigen/Core>

#include "armeye/sim/scene.hpp"

namespace armeye::sim::detail {

/// splitmix64 finaliser: a well-mixed 64-bit hash.
inline std::uint64_t Mix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

inline std::uint64_t Hash(std::uint64_t a, std::uint64_t b, std::uint64_t c = 0,
                          std::uint64_t d = 0) {
  return Mix64(Mix64(Mix64(Mix64(a) ^ b) ^ c) ^ d);
}

/// Uniform in [0, 1) from a hash.
inline double Unit(std::uint64_t h) {
  return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0);
}

/// Approximately standard normal sample from a hash: the sum of four 16-bit uniforms
/// (Irwin-Hall), centred and scaled to unit variance. Bounded by +-3.46.
inline double Gaussian(std::uint64_t h) {
  const std::uint64_t m = Mix64(h);
  const double sum =
      static_cast<double>((m & 0xffff) + ((m >> 16) & 0xffff) + ((m >> 32) & 0xffff) + (m >> 48));
  return (sum / 65535.0 - 2.0) * 1.7320508075688772;
}

/// Cheap lattice hash in [0, 1): one mixing round over the combined coordinates.
inline double Lattice(std::int64_t x, std::int64_t y, std::int64_t z, std::uint64_t seed) {
  const std::uint64_t k = static_cast<std::uint64_t>(x) * 0x9e3779b185ebca87ULL ^
                          static_cast<std::uint64_t>(y) * 0xc2b2ae3d27d4eb4fULL ^
                          static_cast<std::uint64_t>(z) * 0x165667b19e3779f9ULL ^ seed;
  return Unit(Mix64(k));
}

inline double Smooth(double t) {
  return t * t * (3.0 - 2.0 * t);
}

/// Trilinear value noise in [0, 1] with lattice spacing 1.
inline double ValueNoise(const Eigen::Vector3d& p, std::uint64_t seed) {
  const double fx = std::floor(p.x()), fy = std::floor(p.y()), fz = std::floor(p.z());
  const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy),
             iz = static_cast<std::int64_t>(fz);
  const double tx = Smooth(p.x() - fx), ty = Smooth(p.y() - fy), tz = Smooth(p.z() - fz);
  double c[2][2];
  for (int dz = 0; dz < 2; ++dz)
    for (int dy = 0; dy < 2; ++dy) {
      const double a = Lattice(ix, iy + dy, iz + dz, seed);
      const double b = Lattice(ix + 1, iy + dy, iz + dz, seed);
      c[dz][dy] = a + (b - a) * tx;
    }
  const double lo = c[0][0] + (c[0][1] - c[0][0]) * ty;
  const double hi = c[1][0] + (c[1][1] - c[1][0]) * ty;
  return lo + (hi - lo) * tz;
}

/// Fractal sum of `octaves` value noises, normalised to [0, 1].
inline double Fbm(const Eigen::Vector3d& p, int octaves, std::uint64_t seed) {
  double sum = 0.0, amp = 1.0, norm = 0.0, freq = 1.0;
  for (int i = 0; i < octaves; ++i) {
    sum += amp * ValueNoise(p * freq, seed + static_cast<std::uint64_t>(i) * 7919);
    norm += amp;
    amp *= 0.5;
    freq *= 2.03;
  }
  return sum / norm;
}

/// Albedo (linear RGB) of a material at a local point. `grain_axis` is the primitive's longest
/// local axis (wood grain runs along it). `seed` makes each primitive's texture distinct.
inline Eigen::Vector3d Albedo(const Material& m, const Eigen::Vector3d& p_local, int grain_axis,
                              std::uint64_t seed) {
  double w = 0.0;  // 0 -> color, 1 -> color2
  const double s = m.scale_m;
  switch (m.texture) {
    case Texture::kFlat:
      return m.color;
    case Texture::kWood:
    case Texture::kPaintedWood: {
      // Growth rings around a line parallel to the grain axis, 0.3 m behind the surface, bent by
      // low-frequency noise; fine pores stretched along the grain.
      const int a = grain_axis, b = (grain_axis + 1) % 3, c = (grain_axis + 2) % 3;
      Eigen::Vector3d q;
      q[0] = p_local[a];
      q[1] = p_local[b];
      q[2] = p_local[c];
      const Eigen::Vector3d warp_p(q[0] * 1.5, q[1] * 6.0, q[2] * 6.0);
      const double warp = 0.35 * (Fbm(warp_p, 2, seed) - 0.5);
      const double r = std::hypot(q[1] + 0.31, q[2] + 0.23) + warp * 0.2;
      const double ring = 0.5 + 0.5 * std::sin(6.283185307179586 * r / s);
      const double late = ring * ring * ring;
      const Eigen::Vector3d pore_p(q[0] * 40.0, q[1] * 900.0, q[2] * 900.0);
      const double pores = ValueNoise(pore_p, seed ^ 0xabcdULL);
      w = 0.75 * late + 0.25 * pores;
      break;
    }
    case Texture::kChecker: {
      const auto cell = [&](double v) { return static_cast<std::int64_t>(std::floor(v / s)); };
      w = ((cell(p_local.x()) + cell(p_local.y()) + cell(p_local.z())) & 1) ? 1.0 : 0.0;
      break;
    }
    case Texture::kNoise:
      w = std::clamp(1.6 * (Fbm(p_local / s, 4, seed) - 0.5) + 0.5, 0.0, 1.0);
      break;
    case Texture::kSand: {
      const double grains = ValueNoise(p_local / s, seed);
      const double dunes = Fbm(p_local / (12.0 * s), 3, seed ^ 0x77ULL);
      w = std::clamp(0.65 * grains + 0.6 * (dunes - 0.5) + 0.2, 0.0, 1.0);
      break;
    }
  }
  return m.color + (m.contrast * w) * (m.color2 - m.color);
}

/// Radiance of the procedural room seen in a mirror direction (unit, base frame, z up): brighter
/// above, two ceiling lamps and a window, soft clutter. What polished handles reflect.
inline double EnvironmentRadiance(const Eigen::Vector3d& r) {
  double e = 0.28 + 0.22 * r.z();
  const Eigen::Vector3d lamps[3] = {Eigen::Vector3d(0.3, 0.2, 0.93).normalized(),
                                    Eigen::Vector3d(-0.4, -0.5, 0.77).normalized(),
                                    Eigen::Vector3d(-0.9, 0.35, 0.25).normalized()};
  const double widths[3] = {0.004, 0.004, 0.03};
  const double gains[3] = {2.5, 2.0, 0.9};
  for (int i = 0; i < 3; ++i) e += gains[i] * std::exp(-(1.0 - r.dot(lamps[i])) / widths[i]);
  e += 0.25 * (Fbm(r * 3.0, 2, 0x5eedULL) - 0.5);
  return std::max(0.0, e);
}

/// The projector's random-dot pattern at pattern coordinates (pixels, continuous), in [0, 1]:
/// each pattern pixel is lit with probability `density`, bilinearly interpolated (lens blur).
inline double DotPattern(double x, double y, double density, std::uint64_t seed) {
  const double fx = std::floor(x - 0.5), fy = std::floor(y - 0.5);
  const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy);
  const double tx = x - 0.5 - fx, ty = y - 0.5 - fy;
  auto dot = [&](std::int64_t u, std::int64_t v) {
    return Lattice(u, v, 0x9a77e2eULL, seed) < density ? 1.0 : 0.0;
  };
  const double a = dot(ix, iy) + (dot(ix + 1, iy) - dot(ix, iy)) * tx;
  const double b = dot(ix, iy + 1) + (dot(ix + 1, iy + 1) - dot(ix, iy + 1)) * tx;
  return a + (b - a) * ty;
}

}  // namespace armeye::sim::detail
