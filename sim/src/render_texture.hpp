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

/// Uniform in [0, 1) from a hash. (h >> 11 fits in 53 bits: the signed conversion is exact and one
/// instruction, where an unsigned 64-bit one is several.)
inline double Unit(std::uint64_t h) {
  return static_cast<double>(static_cast<std::int64_t>(h >> 11)) * (1.0 / 9007199254740992.0);
}

/// Approximately standard normal sample from a hash: the sum of four 16-bit uniforms
/// (Irwin-Hall), centred and scaled to unit variance. Bounded by +-3.46.
inline double Gaussian(std::uint64_t h) {
  const std::uint64_t m = Mix64(h);
  const auto sum = static_cast<double>(static_cast<std::int64_t>(
      (m & 0xffff) + ((m >> 16) & 0xffff) + ((m >> 32) & 0xffff) + (m >> 48)));
  return (sum / 65535.0 - 2.0) * 1.7320508075688772;
}

/// std::floor, bit for bit, without the libm call (x86-64 without SSE4.1 has no rounding
/// instruction). Values beyond +-2^52 are already integers.
inline double Floor(double x) {
  if (!(std::abs(x) < 4503599627370496.0)) return x;
  const double t = static_cast<double>(static_cast<std::int64_t>(x));
  return t > x ? t - 1.0 : t;
}

// Lattice hash constants per axis: the key of (x, y, z) is x*kX ^ y*kY ^ z*kZ ^ seed (mod 2^64).
inline constexpr std::uint64_t kLatticeX = 0x9e3779b185ebca87ULL;
inline constexpr std::uint64_t kLatticeY = 0xc2b2ae3d27d4eb4fULL;
inline constexpr std::uint64_t kLatticeZ = 0x165667b19e3779f9ULL;

/// Cheap lattice hash in [0, 1): one mixing round over the combined coordinates.
inline double Lattice(std::int64_t x, std::int64_t y, std::int64_t z, std::uint64_t seed) {
  const std::uint64_t k = static_cast<std::uint64_t>(x) * kLatticeX ^
                          static_cast<std::uint64_t>(y) * kLatticeY ^
                          static_cast<std::uint64_t>(z) * kLatticeZ ^ seed;
  return Unit(Mix64(k));
}

inline double Smooth(double t) {
  return t * t * (3.0 - 2.0 * t);
}

/// The eight lattice values around cell (ix, iy, iz), index dx + 2 dy + 4 dz: Lattice() at each
/// corner, with (x + 1) k = x k + k mod 2^64 saving all but three multiplications.
inline void LatticeCorners(std::int64_t ix, std::int64_t iy, std::int64_t iz, std::uint64_t seed,
                           double* v) {
  const std::uint64_t hx0 = static_cast<std::uint64_t>(ix) * kLatticeX, hx1 = hx0 + kLatticeX;
  const std::uint64_t hy0 = static_cast<std::uint64_t>(iy) * kLatticeY, hy1 = hy0 + kLatticeY;
  const std::uint64_t hz = static_cast<std::uint64_t>(iz) * kLatticeZ;
  const std::uint64_t hz0 = hz ^ seed, hz1 = (hz + kLatticeZ) ^ seed;
  v[0] = Unit(Mix64(hx0 ^ hy0 ^ hz0));
  v[1] = Unit(Mix64(hx1 ^ hy0 ^ hz0));
  v[2] = Unit(Mix64(hx0 ^ hy1 ^ hz0));
  v[3] = Unit(Mix64(hx1 ^ hy1 ^ hz0));
  v[4] = Unit(Mix64(hx0 ^ hy0 ^ hz1));
  v[5] = Unit(Mix64(hx1 ^ hy0 ^ hz1));
  v[6] = Unit(Mix64(hx0 ^ hy1 ^ hz1));
  v[7] = Unit(Mix64(hx1 ^ hy1 ^ hz1));
}

/// The corner values of the last lattice cell one noise octave used. They are a pure function
/// of (cell, seed), so reusing them when the next lookup falls in the same cell (as it does for
/// neighbouring pixels in all but the finest octaves) gives the same result bit for bit. Owned
/// by one thread; a default-constructed cell matches nothing.
struct LatticeCell {
  std::int64_t ix = 0, iy = 0, iz = 0;
  std::uint64_t seed = 0;
  bool valid = false;
  double v[8];  // LatticeCorners order
};

/// Trilinear value noise in [0, 1] with lattice spacing 1. `cache` (optional, one per octave and
/// thread) only saves hashing; the result does not depend on it.
inline double ValueNoise(const Eigen::Vector3d& p, std::uint64_t seed,
                         LatticeCell* cache = nullptr) {
  const double fx = Floor(p.x()), fy = Floor(p.y()), fz = Floor(p.z());
  const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy),
             iz = static_cast<std::int64_t>(fz);
  const double tx = Smooth(p.x() - fx), ty = Smooth(p.y() - fy), tz = Smooth(p.z() - fz);
  double corners[8];
  const double* v = corners;
  if (cache) {
    if (!(cache->valid && cache->ix == ix && cache->iy == iy && cache->iz == iz &&
          cache->seed == seed)) {
      LatticeCorners(ix, iy, iz, seed, cache->v);
      cache->ix = ix;
      cache->iy = iy;
      cache->iz = iz;
      cache->seed = seed;
      cache->valid = true;
    }
    v = cache->v;
  } else {
    LatticeCorners(ix, iy, iz, seed, corners);
  }
  const double c00 = v[0] + (v[1] - v[0]) * tx, c01 = v[2] + (v[3] - v[2]) * tx;
  const double c10 = v[4] + (v[5] - v[4]) * tx, c11 = v[6] + (v[7] - v[6]) * tx;
  const double lo = c00 + (c01 - c00) * ty;
  const double hi = c10 + (c11 - c10) * ty;
  return lo + (hi - lo) * tz;
}

/// Fractal sum of `octaves` value noises, normalised to [0, 1]. `caches` (optional) holds one
/// LatticeCell per octave.
inline double Fbm(const Eigen::Vector3d& p, int octaves, std::uint64_t seed,
                  LatticeCell* caches = nullptr) {
  double sum = 0.0, amp = 1.0, norm = 0.0, freq = 1.0;
  for (int i = 0; i < octaves; ++i) {
    sum += amp * ValueNoise(p * freq, seed + static_cast<std::uint64_t>(i) * 7919,
                            caches ? caches + i : nullptr);
    norm += amp;
    amp *= 0.5;
    freq *= 2.03;
  }
  return sum / norm;
}

/// Per-thread lattice caches of every noise lookup of Albedo and EnvironmentRadiance, one
/// LatticeCell per octave and use. Results never depend on it (see LatticeCell).
struct NoiseCache {
  LatticeCell texture[4];      // Albedo: noise octaves; wood warp 0-1; sand dunes 1-3
  LatticeCell fine;            // Albedo: wood pores; sand grains
  LatticeCell environment[2];  // EnvironmentRadiance
  // DotPattern: the four pattern pixels around the last lookup.
  struct {
    std::int64_t ix = 0, iy = 0;
    std::uint64_t seed = 0;
    double density = 0.0;
    bool valid = false;
    double d00 = 0.0, d10 = 0.0, d01 = 0.0, d11 = 0.0;
  } dots;
};

/// Albedo (linear RGB) of a material at a local point. `grain_axis` is the primitive's longest
/// local axis (wood grain runs along it). `seed` makes each primitive's texture distinct.
/// `cache` (optional, per thread) only saves hashing.
inline Eigen::Vector3d Albedo(const Material& m, const Eigen::Vector3d& p_local, int grain_axis,
                              std::uint64_t seed, NoiseCache* cache = nullptr) {
  LatticeCell* octaves = cache ? cache->texture : nullptr;
  LatticeCell* fine = cache ? &cache->fine : nullptr;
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
      const double warp = 0.35 * (Fbm(warp_p, 2, seed, octaves) - 0.5);
      const double r = std::hypot(q[1] + 0.31, q[2] + 0.23) + warp * 0.2;
      const double ring = 0.5 + 0.5 * std::sin(6.283185307179586 * r / s);
      const double late = ring * ring * ring;
      const Eigen::Vector3d pore_p(q[0] * 40.0, q[1] * 900.0, q[2] * 900.0);
      const double pores = ValueNoise(pore_p, seed ^ 0xabcdULL, fine);
      w = 0.75 * late + 0.25 * pores;
      break;
    }
    case Texture::kChecker: {
      const auto cell = [&](double v) { return static_cast<std::int64_t>(Floor(v / s)); };
      w = ((cell(p_local.x()) + cell(p_local.y()) + cell(p_local.z())) & 1) ? 1.0 : 0.0;
      break;
    }
    case Texture::kNoise:
      w = std::clamp(1.6 * (Fbm(p_local / s, 4, seed, octaves) - 0.5) + 0.5, 0.0, 1.0);
      break;
    case Texture::kSand: {
      const double grains = ValueNoise(p_local / s, seed, fine);
      const double dunes =
          Fbm(p_local / (12.0 * s), 3, seed ^ 0x77ULL, octaves ? octaves + 1 : nullptr);
      w = std::clamp(0.65 * grains + 0.6 * (dunes - 0.5) + 0.2, 0.0, 1.0);
      break;
    }
  }
  return m.color + (m.contrast * w) * (m.color2 - m.color);
}

/// Radiance of the procedural room seen in a mirror direction (unit, base frame, z up): brighter
/// above, two ceiling lamps and a window, soft clutter. What polished handles reflect.
/// `cache` (optional, per thread) only saves hashing.
inline double EnvironmentRadiance(const Eigen::Vector3d& r, NoiseCache* cache = nullptr) {
  double e = 0.28 + 0.22 * r.z();
  static const Eigen::Vector3d lamps[3] = {Eigen::Vector3d(0.3, 0.2, 0.93).normalized(),
                                           Eigen::Vector3d(-0.4, -0.5, 0.77).normalized(),
                                           Eigen::Vector3d(-0.9, 0.35, 0.25).normalized()};
  const double widths[3] = {0.004, 0.004, 0.03};
  const double gains[3] = {2.5, 2.0, 0.9};
  for (int i = 0; i < 3; ++i) e += gains[i] * std::exp(-(1.0 - r.dot(lamps[i])) / widths[i]);
  e += 0.25 * (Fbm(r * 3.0, 2, 0x5eedULL, cache ? cache->environment : nullptr) - 0.5);
  return std::max(0.0, e);
}

/// The projector's random-dot pattern at pattern coordinates (pixels, continuous), in [0, 1]:
/// each pattern pixel is lit with probability `density`, bilinearly interpolated (lens blur).
/// `cache` (optional, per thread) only saves hashing: the next pixel of a row mostly looks up
/// the same pattern pixels, or the next column of them.
inline double DotPattern(double x, double y, double density, std::uint64_t seed,
                         NoiseCache* cache = nullptr) {
  const double fx = Floor(x - 0.5), fy = Floor(y - 0.5);
  const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy);
  const double tx = x - 0.5 - fx, ty = y - 0.5 - fy;
  // Branch-free: lit or not is a coin flip per pattern pixel.
  auto dot = [&](std::int64_t u, std::int64_t v) {
    return static_cast<double>(static_cast<int>(Lattice(u, v, 0x9a77e2eULL, seed) < density));
  };
  double d00, d10, d01, d11;
  auto* c = cache ? &cache->dots : nullptr;
  if (c && c->valid && c->iy == iy && c->seed == seed && c->density == density &&
      (c->ix == ix || c->ix + 1 == ix)) {
    if (c->ix == ix) {
      d00 = c->d00;
      d10 = c->d10;
      d01 = c->d01;
      d11 = c->d11;
    } else {  // one pattern column further: its left column is the cached right one
      d00 = c->d10;
      d01 = c->d11;
      d10 = dot(ix + 1, iy);
      d11 = dot(ix + 1, iy + 1);
    }
  } else {
    d00 = dot(ix, iy);
    d10 = dot(ix + 1, iy);
    d01 = dot(ix, iy + 1);
    d11 = dot(ix + 1, iy + 1);
  }
  if (c) {
    c->ix = ix;
    c->iy = iy;
    c->seed = seed;
    c->density = density;
    c->valid = true;
    c->d00 = d00;
    c->d10 = d10;
    c->d01 = d01;
    c->d11 = d11;
  }
  const double a = d00 + (d10 - d00) * tx;
  const double b = d01 + (d11 - d01) * tx;
  return a + (b - a) * ty;
}

}  // namespace armeye::sim::detail
