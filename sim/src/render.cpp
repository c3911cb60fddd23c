#include "armeye/sim/render.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <iterator>
#include <limits>
#include <stdexcept>
#include <thread>
#include <vector>

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include "render_geometry.hpp"
#include "render_texture.hpp"

namespace armeye::sim {

using detail::kInf;

bool RenderOptions::IsValid(std::string* error) const {
  if (threads < 0) {
    if (error) *error = "threads must be >= 0, got " + std::to_string(threads);
    return false;
  }
  return true;
}

bool ScanRenderOptions::IsValid(std::string* error) const {
  if (threads < 0) {
    if (error) *error = "threads must be >= 0, got " + std::to_string(threads);
    return false;
  }
  if (!(depth_unit_m > 0.0) || !std::isfinite(depth_unit_m)) {
    if (error) *error = "depth_unit_m must be positive";
    return false;
  }
  return true;
}

namespace {

constexpr int kTile = 16;
constexpr double kNearM = 1e-4;          // primary rays start this far in front of the camera
constexpr double kShadowOffsetM = 1e-6;  // shadow rays leave the surface along its normal
constexpr double kHandleSampleSpacingM = 0.0005;  // handle truth: surface sample spacing

// A primitive placed in the base frame, with what every ray needs precomputed.
struct Placed {
  Shape shape;
  Eigen::Vector3d size;
  Eigen::Matrix3d R_base_local;
  Eigen::Vector3d t_base_local;
  Eigen::Matrix3d R_local_base;
  Eigen::Vector3d half_extents;  // local AABB
  Eigen::Vector3d center_base;
  double radius_m;  // bounding sphere, kInf for unbounded planes
  // Bounded primitives: an axis-aligned box in the base frame holding the primitive, padded so
  // that rounding can never make it reject a segment the exact test accepts.
  Eigen::Vector3d box_lo_base, box_hi_base;
  // Planes: the unit normal and offset (n . x = offset_m on the plane), base frame.
  Eigen::Vector3d normal_base;
  double offset_m;
  const Material* material;
  int label;
  int grain_axis;
  std::uint64_t texture_seed;
};

std::vector<Placed> PlaceAll(const Scene& scene) {
  std::vector<Placed> out;
  std::uint64_t index = 0;
  for (const Object& o : scene.objects) {
    for (const Primitive& p : o.parts) {
      Placed q;
      q.shape = p.shape;
      q.size = p.size_m;
      const Eigen::Isometry3d T = o.T_base_object * p.T_object_part;
      q.R_base_local = T.linear();
      q.t_base_local = T.translation();
      q.R_local_base = q.R_base_local.transpose();
      q.half_extents = detail::LocalHalfExtents(p.shape, p.size_m);
      q.center_base = q.t_base_local;
      q.radius_m = q.half_extents.allFinite() ? q.half_extents.norm() : kInf;
      if (q.radius_m < kInf) {
        const Eigen::Vector3d half_base = q.R_base_local.cwiseAbs() * q.half_extents;
        const Eigen::Vector3d pad =
            Eigen::Vector3d::Constant(1e-9 + 1e-9 * (q.t_base_local.norm() + q.radius_m));
        q.box_lo_base = q.t_base_local - half_base - pad;
        q.box_hi_base = q.t_base_local + half_base + pad;
      }
      q.normal_base = q.R_base_local.col(2);
      q.offset_m = q.normal_base.dot(q.t_base_local);
      q.material = &scene.materials[static_cast<std::size_t>(p.material)];
      q.label = o.label;
      const Eigen::Vector3d e = q.half_extents.cwiseMin(1e6);
      q.grain_axis = 0;
      for (int i = 1; i < 3; ++i)
        if (e[i] > e[q.grain_axis]) q.grain_axis = i;
      if (p.shape == Shape::kPlane) q.grain_axis = e.y() > e.x() ? 1 : 0;
      q.texture_seed = detail::Hash(scene.seed, 0x7e47u, index++);
      out.push_back(q);
    }
  }
  return out;
}

// Per-view data of one primitive: the camera centre in its frame and the map from camera-frame
// ray directions to local ones.
struct ViewPrim {
  Eigen::Vector3d o_local;
  Eigen::Matrix3d M_local_camera;
};

// Light-space culling for shadow rays: every occluder of the segment from a light L to a point p
// lies on the ray from L through p, so it covers p's direction as seen from L. Primitives are
// binned by the directions their local boxes cover (a gnomonic grid around the scene's mean
// direction); primitives reaching behind the light's image plane, or unbounded, are in `always`.
struct LightGrid {
  Eigen::Vector3d light_base;
  Eigen::Matrix3d R_view_base;  // rows: grid x, grid y, mean direction
  double half_tan = 1.0;        // the grid spans [-half_tan, half_tan]^2 in x/z, y/z
  int cells = 0;
  double cell_scale = 0.0, cell_offset = 0.0;  // cell coordinate = (x/z) cell_scale + cell_offset
  std::vector<std::vector<int>> cell_prims;    // bounded primitives per cell (plus `always`)
  std::vector<int> always;
  const std::vector<int>& Candidates(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d q = R_view_base * (p - light_base);
    if (!(q.z() > 0.0) || cells == 0) return all;
    const double inv_z = 1.0 / q.z();
    const double gx = q.x() * inv_z * cell_scale + cell_offset;
    const double gy = q.y() * inv_z * cell_scale + cell_offset;
    if (!(gx >= 0.0 && gy >= 0.0 && gx < cells && gy < cells)) return always;
    // Non-negative: truncation is the floor.
    return cell_prims[static_cast<std::size_t>(static_cast<int>(gy) * cells +
                                               static_cast<int>(gx))];
  }
  std::vector<int> all;
};

struct Frame {
  const Scene* scene;
  const PinholeCamera* camera;
  std::vector<Placed> prims;
  std::vector<ViewPrim> view;
  Eigen::Matrix3d R_base_camera;
  Eigen::Vector3d c_base;
  int tiles_x, tiles_y;
  std::vector<std::vector<int>> tile_prims;
  bool projector;
  Eigen::Isometry3d T_projector_base;
  double projector_tan_half;
  std::uint64_t dot_seed;              // the projector pattern's seed
  std::vector<LightGrid> light_grids;  // per Scene::lights entry
  LightGrid projector_grid;
};

// Screen tiles each primitive can cover: its local box's 8 corners projected, or all tiles when
// the box reaches behind the camera, is unbounded, or the camera is distorted.
void BuildTiles(Frame* f) {
  const PinholeCamera& cam = *f->camera;
  f->tiles_x = (cam.width + kTile - 1) / kTile;
  f->tiles_y = (cam.height + kTile - 1) / kTile;
  f->tile_prims.assign(static_cast<std::size_t>(f->tiles_x * f->tiles_y), {});
  const Eigen::Matrix3d R_camera_base = f->R_base_camera.transpose();
  for (int k = 0; k < static_cast<int>(f->prims.size()); ++k) {
    const Placed& p = f->prims[static_cast<std::size_t>(k)];
    int x0 = 0, x1 = f->tiles_x - 1, y0 = 0, y1 = f->tiles_y - 1;
    bool full = !p.half_extents.allFinite() || cam.HasDistortion();
    if (!full) {
      double umin = kInf, umax = -kInf, vmin = kInf, vmax = -kInf;
      for (int c = 0; c < 8 && !full; ++c) {
        const Eigen::Vector3d corner_local((c & 1 ? 1 : -1) * p.half_extents.x(),
                                           (c & 2 ? 1 : -1) * p.half_extents.y(),
                                           (c & 4 ? 1 : -1) * p.half_extents.z());
        const Eigen::Vector3d q =
            R_camera_base * (p.R_base_local * corner_local + p.t_base_local - f->c_base);
        if (q.z() <= kNearM) {
          full = true;
          break;
        }
        const double u = cam.fx * q.x() / q.z() + cam.cx, v = cam.fy * q.y() / q.z() + cam.cy;
        umin = std::min(umin, u);
        umax = std::max(umax, u);
        vmin = std::min(vmin, v);
        vmax = std::max(vmax, v);
      }
      if (!full) {
        if (umax < -1.0 || vmax < -1.0 || umin > cam.width + 1.0 || vmin > cam.height + 1.0)
          continue;
        x0 = std::max(0, static_cast<int>(std::floor((umin - 1.0) / kTile)));
        x1 = std::min(f->tiles_x - 1, static_cast<int>(std::floor((umax + 1.0) / kTile)));
        y0 = std::max(0, static_cast<int>(std::floor((vmin - 1.0) / kTile)));
        y1 = std::min(f->tiles_y - 1, static_cast<int>(std::floor((vmax + 1.0) / kTile)));
      }
    }
    for (int ty = y0; ty <= y1; ++ty)
      for (int tx = x0; tx <= x1; ++tx)
        f->tile_prims[static_cast<std::size_t>(ty * f->tiles_x + tx)].push_back(k);
  }
}

LightGrid BuildLightGrid(const std::vector<Placed>& prims, const Eigen::Vector3d& light) {
  constexpr int kCells = 48;
  LightGrid g;
  g.light_base = light;
  for (int k = 0; k < static_cast<int>(prims.size()); ++k) g.all.push_back(k);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  int bounded = 0;
  for (const Placed& p : prims)
    if (p.radius_m < kInf) {
      mean += (p.center_base - light).normalized();
      ++bounded;
    }
  if (bounded == 0 || mean.norm() < 1e-6) {
    g.always = g.all;
    return g;
  }
  const Eigen::Vector3d z = mean.normalized();
  const Eigen::Vector3d x = (std::abs(z.z()) < 0.9 ? z.cross(Eigen::Vector3d::UnitZ())
                                                   : z.cross(Eigen::Vector3d::UnitX()))
                                .normalized();
  g.R_view_base.row(0) = x.transpose();
  g.R_view_base.row(1) = z.cross(x).transpose();
  g.R_view_base.row(2) = z.transpose();
  struct Rect {
    int k;
    double x0, x1, y0, y1;
  };
  std::vector<Rect> rects;
  double extent = 1e-6;
  for (int k = 0; k < static_cast<int>(prims.size()); ++k) {
    const Placed& p = prims[static_cast<std::size_t>(k)];
    bool everywhere = !(p.radius_m < kInf);
    Rect r{k, kInf, -kInf, kInf, -kInf};
    for (int c = 0; c < 8 && !everywhere; ++c) {
      const Eigen::Vector3d corner_local((c & 1 ? 1 : -1) * p.half_extents.x(),
                                         (c & 2 ? 1 : -1) * p.half_extents.y(),
                                         (c & 4 ? 1 : -1) * p.half_extents.z());
      const Eigen::Vector3d q =
          g.R_view_base * (p.R_base_local * corner_local + p.t_base_local - light);
      if (q.z() <= 1e-3) {
        everywhere = true;
        break;
      }
      const double inv_z = 1.0 / q.z();
      r.x0 = std::min(r.x0, q.x() * inv_z);
      r.x1 = std::max(r.x1, q.x() * inv_z);
      r.y0 = std::min(r.y0, q.y() * inv_z);
      r.y1 = std::max(r.y1, q.y() * inv_z);
    }
    // Rounding of a shadowed point's direction versus the corners': pad.
    const double pad =
        1e-9 * (1.0 + std::max({std::abs(r.x0), std::abs(r.x1), std::abs(r.y0), std::abs(r.y1)}));
    r.x0 -= pad;
    r.x1 += pad;
    r.y0 -= pad;
    r.y1 += pad;
    if (everywhere) {
      g.always.push_back(k);
      continue;
    }
    extent = std::max({extent, std::abs(r.x0), std::abs(r.x1), std::abs(r.y0), std::abs(r.y1)});
    rects.push_back(r);
  }
  g.half_tan = extent * 1.001;
  g.cells = kCells;
  g.cell_prims.assign(static_cast<std::size_t>(kCells * kCells), {});
  g.cell_scale = 0.5 * kCells / g.half_tan;
  g.cell_offset = 0.5 * kCells;
  auto cell = [&](double t) {
    return std::clamp(static_cast<int>(std::floor(t * g.cell_scale + g.cell_offset)), 0,
                      kCells - 1);
  };
  // Primitives in index order in every cell, so that the shadow test order is fixed.
  std::vector<std::vector<int>> lists(static_cast<std::size_t>(kCells * kCells));
  for (const Rect& r : rects)
    for (int cy = cell(r.y0); cy <= cell(r.y1); ++cy)
      for (int cx = cell(r.x0); cx <= cell(r.x1); ++cx)
        lists[static_cast<std::size_t>(cy * kCells + cx)].push_back(r.k);
  for (std::size_t i = 0; i < lists.size(); ++i) {
    std::vector<int>& l = g.cell_prims[i];
    std::merge(lists[i].begin(), lists[i].end(), g.always.begin(), g.always.end(),
               std::back_inserter(l));
  }
  return g;
}

Frame Prepare(const Scene& scene, const PinholeCamera& camera, const Eigen::Isometry3d& T,
              bool projector_on) {
  Frame f;
  f.scene = &scene;
  f.camera = &camera;
  f.prims = PlaceAll(scene);
  f.R_base_camera = T.linear();
  f.c_base = T.translation();
  for (const Placed& p : f.prims)
    f.view.push_back({p.R_local_base * (f.c_base - p.t_base_local), p.R_local_base * T.linear()});
  BuildTiles(&f);
  f.projector = projector_on && scene.projector.enabled;
  f.T_projector_base = scene.projector.T_base_projector.inverse();
  f.dot_seed = detail::Hash(scene.seed, 0xd075u);
  f.projector_tan_half = std::tan(0.5 * scene.projector.fov_deg * 3.14159265358979323846 / 180.0);
  for (const PointLight& l : scene.lights)
    f.light_grids.push_back(l.shadows ? BuildLightGrid(f.prims, l.position_m) : LightGrid{});
  if (f.projector && scene.projector.shadows)
    f.projector_grid = BuildLightGrid(f.prims, scene.projector.T_base_projector.translation());
  return f;
}

// True when the segment p + t (q - p), t in (0, 1), hits any primitive. `self` is the primitive
// p lies on, skipped: every shape is convex, so it cannot hide a point on its own surface from a
// light on the outer side of the tangent plane (the caller only asks for those).
// Conservative: false only when the segment p + t d, t in [0, 1], misses the box [lo, hi]
// (slab test; inv_d = 1 / d componentwise, IEEE: +-inf where d is 0).
bool SegmentMayHitBox(const Eigen::Vector3d& p, const Eigen::Vector3d& inv_d,
                      const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  // Branch-free (which boxes a shadow ray passes is unpredictable). Where d[i] is 0, inv_d[i]
  // is +-inf and the slab is (-inf, inf) or empty; a NaN (p exactly on a face, d[i] = 0) leaves
  // the interval as it is (std::max/min return their first argument then): conservative.
  double t0 = 0.0, t1 = 1.0;
  for (int i = 0; i < 3; ++i) {
    const double a = (lo[i] - p[i]) * inv_d[i], b = (hi[i] - p[i]) * inv_d[i];
    t0 = std::max(t0, std::min(a, b));
    t1 = std::min(t1, std::max(a, b));
  }
  return t0 <= t1;
}

bool Occluded(const Frame& f, const LightGrid& grid, const Eigen::Vector3d& p,
              const Eigen::Vector3d& q, int self) {
  const Eigen::Vector3d d = q - p;
  Eigen::Vector3d inv_d;
  bool have_inv_d = false;  // most segments meet only self and planes: no divisions then
  for (int k : grid.Candidates(p)) {
    if (k == self) continue;
    const Placed& prim = f.prims[static_cast<std::size_t>(k)];
    if (prim.shape == Shape::kPlane) {
      // Both ends strictly on one side: the segment cannot cross the plane.
      const double sp = prim.normal_base.dot(p) - prim.offset_m;
      const double sq = prim.normal_base.dot(q) - prim.offset_m;
      if ((sp > 1e-12 && sq > 1e-12) || (sp < -1e-12 && sq < -1e-12)) continue;
    }
    if (prim.radius_m < kInf) {
      if (!have_inv_d) {
        inv_d = d.cwiseInverse();
        have_inv_d = true;
      }
      if (!SegmentMayHitBox(p, inv_d, prim.box_lo_base, prim.box_hi_base)) continue;
    }
    const Eigen::Vector3d o_l = prim.R_local_base * (p - prim.t_base_local);
    const Eigen::Vector3d d_l = prim.R_local_base * d;
    if (detail::IntersectLocal(prim.shape, prim.size, o_l, d_l, 0.0, 1.0) < kInf) return true;
  }
  return false;
}

struct Shade {
  Eigen::Vector3d base;     // radiance without the projector
  Eigen::Vector3d pattern;  // radiance the projector adds
};

Shade ShadePoint(const Frame& f, int self, const Eigen::Vector3d& p_local,
                 const Eigen::Vector3d& p_base, const Eigen::Vector3d& view_dir_base,
                 detail::NoiseCache* cache) {
  const Scene& s = *f.scene;
  const Placed& prim = f.prims[static_cast<std::size_t>(self)];
  const Material& m = *prim.material;
  Eigen::Vector3d n = prim.R_base_local * detail::NormalLocal(prim.shape, prim.size, p_local);
  if (n.dot(view_dir_base) > 0.0) n = -n;  // two-sided (planes; inside views)
  const Eigen::Vector3d albedo =
      detail::Albedo(m, p_local, prim.grain_axis, prim.texture_seed, cache);
  const Eigen::Vector3d v = -view_dir_base;
  const Eigen::Vector3d p_off = p_base + kShadowOffsetM * n;
  const bool metal = m.reflectivity > 0.0;
  const Eigen::Vector3d spec_tint = metal ? m.color : Eigen::Vector3d::Ones();

  double diffuse = s.ambient;
  Eigen::Vector3d specular = Eigen::Vector3d::Zero();
  for (std::size_t li = 0; li < s.lights.size(); ++li) {
    const PointLight& light = s.lights[li];
    const Eigen::Vector3d to_light = light.position_m - p_base;
    const double dist = to_light.norm();
    const Eigen::Vector3d l = to_light / dist;
    const double cos_in = n.dot(l);
    if (cos_in <= 0.0) continue;
    if (light.shadows && Occluded(f, f.light_grids[li], p_off, light.position_m, self)) continue;
    const double ratio = light.reference_distance_m / dist;
    const double irr = light.intensity * ratio * ratio;
    diffuse += irr * cos_in;
    if (m.specular > 0.0) {
      const Eigen::Vector3d h = (l + v).normalized();
      specular += (irr * m.specular * std::pow(std::max(0.0, n.dot(h)), m.shininess)) * spec_tint;
    }
  }
  Shade out;
  out.base = albedo * diffuse + specular;
  if (metal) {
    const Eigen::Vector3d r = view_dir_base - 2.0 * view_dir_base.dot(n) * n;
    out.base += (m.reflectivity * detail::EnvironmentRadiance(r, cache)) * m.color;
  }
  out.pattern = Eigen::Vector3d::Zero();
  if (f.projector) {
    const Projector& pr = s.projector;
    const Eigen::Vector3d q = f.T_projector_base * p_base;
    if (q.z() > 0.0) {
      const double x = q.x() / q.z() / f.projector_tan_half,
                   y = q.y() / q.z() / f.projector_tan_half;
      if (std::abs(x) < 1.0 && std::abs(y) < 1.0) {
        const Eigen::Vector3d to_p = pr.T_base_projector.translation() - p_base;
        const double dist = to_p.norm();
        const double cos_in = n.dot(to_p / dist);
        const double res = pr.resolution_px;
        const double dots = cos_in > 0.0
                                ? detail::DotPattern((x + 1.0) * 0.5 * res, (y + 1.0) * 0.5 * res,
                                                     pr.dot_density, f.dot_seed, cache)
                                : 0.0;
        // Shadow rays only where a dot lands.
        if (dots > 0.0 && !(pr.shadows && Occluded(f, f.projector_grid, p_off,
                                                   pr.T_base_projector.translation(), self))) {
          const double ratio = pr.reference_distance_m / dist;
          out.pattern = albedo * (pr.intensity * ratio * ratio * cos_in * dots);
        }
      }
    }
  }
  return out;
}

int ThreadCount(int requested) {
  if (requested > 0) return requested;
  const unsigned hw = std::thread::hardware_concurrency();
  return hw == 0 ? 1 : static_cast<int>(hw);
}

template <typename RowFn>
void ParallelRows(int rows, int threads, const RowFn& fn) {
  std::atomic<int> next{0};
  constexpr int kBlock = 8;
  auto work = [&] {
    for (;;) {
      const int r0 = next.fetch_add(kBlock);
      if (r0 >= rows) return;
      for (int r = r0; r < std::min(rows, r0 + kBlock); ++r) fn(r);
    }
  };
  const int n = std::max(1, std::min(threads, (rows + kBlock - 1) / kBlock));
  std::vector<std::thread> pool;
  for (int i = 1; i < n; ++i) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
}

// The sensor's response to radiance: exposure, clipping and the curve 255 e^gamma, tabulated
// and interpolated linearly (error < 0.01 levels).
class Response {
 public:
  explicit Response(const Sensor& sensor) : exposure_(sensor.exposure), lut_(kLut + 2) {
    for (int i = 0; i <= kLut + 1; ++i)
      lut_[static_cast<std::size_t>(i)] = static_cast<float>(
          255.0 * std::pow(std::min(1.0, static_cast<double>(i) / kLut), sensor.gamma));
  }
  /// Radiance (as stored, float) -> linear 8-bit level before noise and rounding.
  float operator()(float radiance) const {
    const double e = std::clamp(static_cast<double>(radiance) * exposure_, 0.0, 1.0) * kLut;
    const int k = static_cast<int>(e);
    const double t = e - k;
    return static_cast<float>(lut_[static_cast<std::size_t>(k)] * (1.0 - t) +
                              lut_[static_cast<std::size_t>(k) + 1] * t);
  }

 private:
  static constexpr int kLut = 4096;
  double exposure_;
  std::vector<float> lut_;
};

// Response levels -> 8-bit image: optical blur, seeded read noise, rounding. Blurs `levels`
// (CV_32F, the Response of the radiance) in place and writes `image` (reusing its memory when
// it has the right size and type).
void Develop(cv::Mat& levels, const Sensor& sensor, bool noise, std::uint64_t seed, int threads,
             cv::Mat* image) {
  const int channels = levels.channels();
  const int width = levels.cols * channels;
  if (sensor.blur_sigma_px > 0.0)
    cv::GaussianBlur(levels, levels, cv::Size(0, 0), sensor.blur_sigma_px, sensor.blur_sigma_px,
                     cv::BORDER_REPLICATE);
  image->create(levels.size(), CV_8UC(channels));
  const bool add_noise = noise && sensor.noise_sigma > 0.0;
  ParallelRows(levels.rows, threads, [&](int r) {
    const float* in = levels.ptr<float>(r);
    std::uint8_t* o = image->ptr<std::uint8_t>(r);
    const std::uint64_t row_seed =
        seed + static_cast<std::uint64_t>(r) * static_cast<std::uint64_t>(width);
    for (int i = 0; i < width; ++i) {
      double v = in[i];
      if (add_noise)
        v += sensor.noise_sigma * detail::Gaussian(row_seed + static_cast<std::uint64_t>(i));
      // Round half away from zero (std::lround) on the clamped value: v + 0.5 >= 0.5 there.
      o[i] = static_cast<std::uint8_t>(static_cast<int>(std::clamp(v, 0.0, 255.0) + 0.5));
    }
  });
}

}  // namespace

RenderedView Render(const Scene& scene, const PinholeCamera& camera,
                    const Eigen::Isometry3d& T_base_camera, const RenderOptions& options) {
  RenderedView out;
  RenderInto(scene, camera, T_base_camera, options, &out);
  return out;
}

void RenderInto(const Scene& scene, const PinholeCamera& camera,
                const Eigen::Isometry3d& T_base_camera, const RenderOptions& options,
                RenderedView* view, RenderScratch* scratch) {
  if (!view) throw std::invalid_argument("Render: no output view given");
  std::string why;
  if (!scene.IsValid(&why))
    throw std::invalid_argument("Render: scene '" + scene.name + "': " + why);
  if (!camera.IsValid(&why)) throw std::invalid_argument("Render: camera: " + why);
  if (!options.IsValid(&why)) throw std::invalid_argument("Render: options: " + why);
  if (!T_base_camera.matrix().allFinite())
    throw std::invalid_argument("Render: T_base_camera is not finite");

  const Frame f = Prepare(scene, camera, T_base_camera, options.projector_on);
  const int w = camera.width, h = camera.height;
  const bool color = scene.sensor.color;
  const bool split = f.projector && options.want_image_without_pattern;
  const int type = color ? CV_32FC3 : CV_32FC1;
  RenderScratch local_scratch;
  RenderScratch& scr = scratch ? *scratch : local_scratch;
  // The radiance buffers hold the sensor's Response to the radiance (what Develop takes).
  cv::Mat& radiance = scr.levels;
  cv::Mat& radiance_plain = scr.levels_without_pattern;
  radiance.create(h, w, type);
  if (split) radiance_plain.create(h, w, type);
  RenderedView& out = *view;
  // Two outputs on one buffer (a caller's `a = b` header copy) would overwrite each other.
  if (!out.image_without_pattern.empty() && out.image_without_pattern.data == out.image.data)
    out.image_without_pattern.release();
  out.depth_m.create(h, w, CV_32F);
  out.labels.create(h, w, CV_16U);
  const bool distorted = camera.HasDistortion();
  const int threads = ThreadCount(options.threads);
  const Response response(scene.sensor);
  const float nothing = response(0.0f);

  ParallelRows(h, threads, [&](int v) {
    float* rad = radiance.ptr<float>(v);
    float* rad_plain = split ? radiance_plain.ptr<float>(v) : nullptr;
    float* depth = out.depth_m.ptr<float>(v);
    std::uint16_t* label = out.labels.ptr<std::uint16_t>(v);
    const int ty = v / kTile;
    detail::NoiseCache cache;
    for (int u = 0; u < w; ++u) {
      const std::vector<int>& cand =
          f.tile_prims[static_cast<std::size_t>(ty * f.tiles_x + u / kTile)];
      Eigen::Vector3d d_cam;
      if (distorted) {
        d_cam = camera.UnprojectRay({static_cast<double>(u), static_cast<double>(v)});
      } else {
        d_cam = {(u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, 1.0};
      }
      double best_t = kInf;
      int best = -1;
      Eigen::Vector3d best_d = Eigen::Vector3d::Zero();
      for (int k : cand) {
        const ViewPrim& vp = f.view[static_cast<std::size_t>(k)];
        const Eigen::Vector3d d_l = vp.M_local_camera * d_cam;
        const Placed& p = f.prims[static_cast<std::size_t>(k)];
        const double t = detail::IntersectLocal(p.shape, p.size, vp.o_local, d_l, kNearM, best_t);
        if (t < best_t) {
          best_t = t;
          best = k;
          best_d = d_l;
        }
      }
      const int ch = color ? 3 : 1;
      if (best < 0) {
        depth[u] = std::numeric_limits<float>::quiet_NaN();
        label[u] = 0;
        for (int c = 0; c < ch; ++c) {
          rad[u * ch + c] = nothing;
          if (rad_plain) rad_plain[u * ch + c] = nothing;
        }
        continue;
      }
      const Placed& p = f.prims[static_cast<std::size_t>(best)];
      const Eigen::Vector3d p_local =
          f.view[static_cast<std::size_t>(best)].o_local + best_t * best_d;
      const Eigen::Vector3d d_base = f.R_base_camera * d_cam;
      const Eigen::Vector3d p_base = f.c_base + best_t * d_base;
      depth[u] = static_cast<float>(best_t);
      label[u] = static_cast<std::uint16_t>(p.label);
      const Shade s = ShadePoint(f, best, p_local, p_base, d_base.normalized(), &cache);
      if (color) {
        // BGR order in memory.
        for (int c = 0; c < 3; ++c) {
          rad[u * 3 + c] = response(static_cast<float>(s.base[2 - c] + s.pattern[2 - c]));
          if (rad_plain) rad_plain[u * 3 + c] = response(static_cast<float>(s.base[2 - c]));
        }
      } else {
        const Eigen::Vector3d luma(0.299, 0.587, 0.114);
        rad[u] = response(static_cast<float>(luma.dot(s.base + s.pattern)));
        if (rad_plain) rad_plain[u] = response(static_cast<float>(luma.dot(s.base)));
      }
    }
  });

  const std::uint64_t seed = detail::Hash(scene.seed, options.noise_seed, 0x1a6eu);
  Develop(radiance, scene.sensor, options.sensor_noise, seed, threads, &out.image);
  if (!options.want_image_without_pattern) {
    out.image_without_pattern.release();
  } else if (split) {
    // The appearance image is a separate exposure: its own noise.
    Develop(radiance_plain, scene.sensor, options.sensor_noise, detail::Hash(seed, 0xa77eu),
            threads, &out.image_without_pattern);
  } else {
    out.image.copyTo(out.image_without_pattern);
  }
}

// ---------------------------------------------------------------------------------------------
// Handle ground truth (thesis 2.3)

namespace {

// Deterministic surface samples of a primitive in its local frame, about `spacing_m` apart and
// of uniform density over the surface (so that their principal directions are the surface's).
std::vector<Eigen::Vector3d> SurfaceSamples(Shape shape, const Eigen::Vector3d& s,
                                            double spacing_m) {
  constexpr double kPi = 3.14159265358979323846;
  std::vector<Eigen::Vector3d> pts;
  auto count = [&](double length) {
    return std::max(1, static_cast<int>(std::ceil(length / spacing_m)));
  };
  // A rectangle [-a/2, a/2] x [-b/2, b/2] including its edges, emitted as (x, y).
  auto rect = [&](double a, double b, auto&& emit) {
    const int na = count(a), nb = count(b);
    for (int i = 0; i <= na; ++i)
      for (int j = 0; j <= nb; ++j) emit((double(i) / na - 0.5) * a, (double(j) / nb - 0.5) * b);
  };
  // Uniform points on the unit sphere (Fibonacci spiral), poles included.
  auto sphere = [&](int n, auto&& emit) {
    const double golden = kPi * (3.0 - std::sqrt(5.0));
    for (int i = 0; i < n; ++i) {
      const double z = n == 1 ? 1.0 : 1.0 - 2.0 * i / (n - 1.0);
      const double rho = std::sqrt(std::max(0.0, 1.0 - z * z));
      emit(Eigen::Vector3d(rho * std::cos(golden * i), rho * std::sin(golden * i), z));
    }
  };
  // Concentric rings filling a disc of radius r at height z.
  auto disc = [&](double r, double z) {
    const int nr = count(r);
    for (int k = 0; k <= nr; ++k) {
      const double rr = r * k / nr;
      const int nphi = std::max(1, count(2.0 * kPi * rr));
      for (int j = 0; j < nphi; ++j) {
        const double ph = 2.0 * kPi * j / nphi;
        pts.emplace_back(rr * std::cos(ph), rr * std::sin(ph), z);
      }
    }
  };
  switch (shape) {
    case Shape::kPlane:
      rect(s.x(), s.y(), [&](double x, double y) { pts.emplace_back(x, y, 0.0); });
      break;
    case Shape::kBox:
      for (int axis = 0; axis < 3; ++axis) {
        const int b = (axis + 1) % 3, c = (axis + 2) % 3;
        for (double sign : {-1.0, 1.0})
          rect(s[b], s[c], [&](double x, double y) {
            Eigen::Vector3d p;
            p[axis] = sign * 0.5 * s[axis];
            p[b] = x;
            p[c] = y;
            pts.push_back(p);
          });
      }
      break;
    case Shape::kSphere:
    case Shape::kEllipsoid: {
      const Eigen::Vector3d r = shape == Shape::kSphere ? Eigen::Vector3d::Constant(s.x()) : s;
      const double mean_r = std::cbrt(r.prod());
      sphere(std::max(64, count(4.0 * kPi * mean_r * mean_r / spacing_m)),
             [&](const Eigen::Vector3d& u) { pts.push_back(u.cwiseProduct(r)); });
      break;
    }
    case Shape::kCylinder:
    case Shape::kCapsule: {
      const double r = s.x(), h = 0.5 * s.z();
      const int nz = count(s.z()), nphi = std::max(8, count(2.0 * kPi * r));
      for (int i = 0; i <= nz; ++i)
        for (int j = 0; j < nphi; ++j) {
          const double ph = 2.0 * kPi * j / nphi;
          pts.emplace_back(r * std::cos(ph), r * std::sin(ph), -h + s.z() * i / nz);
        }
      if (shape == Shape::kCylinder) {
        disc(r, h);
        disc(r, -h);
      } else {
        sphere(std::max(64, count(4.0 * kPi * r * r / spacing_m)), [&](const Eigen::Vector3d& u) {
          pts.push_back(r * u + Eigen::Vector3d(0.0, 0.0, u.z() >= 0.0 ? h : -h));
        });
      }
      break;
    }
  }
  return pts;
}

struct DoorPlane {
  Eigen::Vector3d point_base;
  Eigen::Vector3d normal_base;  // unit, toward the camera
};

// The door's front face: for a plane its surface; for a box the face the camera looks at.
DoorPlane FindDoorPlane(const Object& door, const Eigen::Vector3d& camera_base) {
  const Primitive& p = door.parts.front();
  const Eigen::Isometry3d T = door.T_base_object * p.T_object_part;
  DoorPlane d;
  if (p.shape == Shape::kPlane) {
    d.point_base = T.translation();
    d.normal_base = T.linear().col(2);
  } else {
    const Eigen::Vector3d half = detail::LocalHalfExtents(p.shape, p.size_m);
    const Eigen::Vector3d to_cam_local = T.linear().transpose() * (camera_base - T.translation());
    int axis = 0;
    double best = -1.0;
    for (int i = 0; i < 3; ++i) {
      const double v = std::abs(to_cam_local[i]) / half[i];
      if (v > best) {
        best = v;
        axis = i;
      }
    }
    const double sign = to_cam_local[axis] >= 0.0 ? 1.0 : -1.0;
    d.normal_base = sign * T.linear().col(axis);
    d.point_base = T.translation() + half[axis] * d.normal_base;
  }
  if (d.normal_base.dot(camera_base - d.point_base) < 0.0) d.normal_base = -d.normal_base;
  return d;
}

}  // namespace

std::optional<HandleTruth> ComputeHandleTruth(const Scene& scene, const PinholeCamera& camera,
                                              const Eigen::Isometry3d& T_base_camera) {
  const Object* handle = scene.Handle();
  if (!handle) return std::nullopt;
  const Object* door = scene.Door();
  if (!door)
    throw std::invalid_argument("ComputeHandleTruth: scene '" + scene.name +
                                "' has a handle but no door");
  const DoorPlane plane = FindDoorPlane(*door, T_base_camera.translation());
  const Eigen::Vector3d n = plane.normal_base;
  Eigen::Vector3d e_h = Eigen::Vector3d::UnitZ().cross(n);  // eq. 2.12 first axis
  if (e_h.norm() < 1e-9) e_h = Eigen::Vector3d::UnitX();    // a horizontal "door": any axis
  e_h.normalize();
  const Eigen::Vector3d e_v = n.cross(e_h);

  // Surface samples of the union of the handle's parts, in front of the door and in the view.
  std::vector<Eigen::Isometry3d> T_parts;
  for (const Primitive& p : handle->parts)
    T_parts.push_back(handle->T_base_object * p.T_object_part);
  const Eigen::Isometry3d T_camera_base = T_base_camera.inverse();
  std::vector<Eigen::Vector3d> kept;
  bool clipped = false;
  for (std::size_t k = 0; k < handle->parts.size(); ++k) {
    const Primitive& p = handle->parts[k];
    if (p.shape == Shape::kPlane && (p.size_m.x() <= 0.0 || p.size_m.y() <= 0.0))
      throw std::invalid_argument("ComputeHandleTruth: handle part " + std::to_string(k) +
                                  " is an unbounded plane");
    for (const Eigen::Vector3d& q_local :
         SurfaceSamples(p.shape, p.size_m, kHandleSampleSpacingM)) {
      const Eigen::Vector3d q = T_parts[k] * q_local;
      bool interior = false;
      for (std::size_t j = 0; j < handle->parts.size() && !interior; ++j)
        if (j != k)
          interior = detail::InsideLocal(handle->parts[j].shape, handle->parts[j].size_m,
                                         T_parts[j].inverse() * q, 1e-9);
      if (interior) continue;
      if (n.dot(q - plane.point_base) < -1e-9) {
        clipped = true;
        continue;
      }
      const Eigen::Vector3d qc = T_camera_base * q;
      Eigen::Vector2d uv;
      if (!camera.Project(qc, &uv) || uv.x() < -0.5 || uv.y() < -0.5 ||
          uv.x() > camera.width - 0.5 || uv.y() > camera.height - 0.5) {
        clipped = true;
        continue;
      }
      kept.push_back(q);
    }
  }
  HandleTruth truth;
  if (kept.empty()) return truth;  // found = false

  // Principal directions of the samples projected on the door plane (eqs. 2.12-2.15).
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const Eigen::Vector3d& q : kept) mean += Eigen::Vector2d(e_h.dot(q), e_v.dot(q));
  mean /= static_cast<double>(kept.size());
  Eigen::Matrix2d M = Eigen::Matrix2d::Zero();
  for (const Eigen::Vector3d& q : kept) {
    const Eigen::Vector2d a = Eigen::Vector2d(e_h.dot(q), e_v.dot(q)) - mean;
    M += a * a.transpose();
  }
  M /= static_cast<double>(kept.size());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(M);
  const double l_small = eig.eigenvalues()(0), l_large = eig.eigenvalues()(1);
  Eigen::Vector3d e_long = e_h;
  if (l_large > 0.0 && l_small < 0.9 * l_large) {
    const Eigen::Vector2d v = eig.eigenvectors().col(1);
    e_long = (v.x() * e_h + v.y() * e_v).normalized();
    // Deterministic sign: toward +e_h, or +e_v for a vertical long axis.
    const double ref = std::abs(e_long.dot(e_h)) > 1e-6 ? e_long.dot(e_h) : e_long.dot(e_v);
    if (ref < 0.0) e_long = -e_long;
    // Within 1 mrad of the door's horizontal or vertical is sampling noise: snap to it.
    if (std::abs(e_long.dot(e_v)) < 1e-3) e_long = e_h;
    if (std::abs(e_long.dot(e_h)) < 1e-3) e_long = e_v;
  }
  const Eigen::Vector3d e_second = n.cross(e_long);
  Eigen::Matrix3d axes;
  axes.row(0) = e_long.transpose();
  axes.row(1) = e_second.transpose();
  axes.row(2) = n.transpose();

  Eigen::Vector3d lo = Eigen::Vector3d::Constant(kInf), hi = Eigen::Vector3d::Constant(-kInf);
  if (!clipped) {
    // Nothing cut away: exact extents from the parts' support functions.
    for (int a = 0; a < 3; ++a) {
      const Eigen::Vector3d dir = axes.row(a).transpose();
      for (std::size_t k = 0; k < handle->parts.size(); ++k) {
        const Primitive& p = handle->parts[k];
        const Eigen::Matrix3d R = T_parts[k].linear();
        const double c = dir.dot(T_parts[k].translation());
        hi[a] = std::max(hi[a], c + detail::SupportLocal(p.shape, p.size_m, R.transpose() * dir));
        lo[a] = std::min(lo[a], c - detail::SupportLocal(p.shape, p.size_m, -R.transpose() * dir));
      }
    }
  } else {
    for (const Eigen::Vector3d& q : kept) {
      const Eigen::Vector3d c = axes * q;
      lo = lo.cwiseMin(c);
      hi = hi.cwiseMax(c);
    }
  }
  truth.found = true;
  truth.box.axes = axes;
  truth.box.size_m = hi - lo;
  truth.box.center_m = axes.transpose() * (0.5 * (lo + hi));
  return truth;
}

// ---------------------------------------------------------------------------------------------

Scan RenderScan(const Scene& scene, const ScanRenderOptions& options) {
  std::string why;
  if (!scene.IsValid(&why))
    throw std::invalid_argument("RenderScan: scene '" + scene.name + "': " + why);
  if (!options.IsValid(&why)) throw std::invalid_argument("RenderScan: options: " + why);
  Scan scan;
  scan.name = scene.name;
  scan.source = "armeye sim render: " + (scene.source.empty() ? scene.name : scene.source);
  scan.depth_unit_m = options.depth_unit_m;
  scan.camera = scene.sensor.camera;
  scan.reference = scene.trajectory.reference;
  const bool projector = scene.projector.enabled;
  RenderScratch scratch;  // the frames' outputs are kept, the intermediate buffers reused
  for (int i = 0; i < scene.trajectory.count; ++i) {
    RenderOptions ro;
    ro.sensor_noise = options.sensor_noise;
    ro.threads = options.threads;
    ro.noise_seed = static_cast<std::uint64_t>(i);
    ro.want_image_without_pattern = projector && i == scan.reference;
    const Eigen::Isometry3d T = scene.trajectory.Pose(i);
    RenderedView view;
    RenderInto(scene, scan.camera, T, ro, &view, &scratch);
    ScanFrame frame;
    frame.image = view.image;
    frame.T_base_camera = T;
    frame.gt_depth_m = view.depth_m;
    if (i == scan.reference) {
      scan.gt.labels = view.labels;
      if (projector) scan.appearance = view.image_without_pattern;
      scan.gt.handle = ComputeHandleTruth(scene, scan.camera, T);
    }
    scan.frames.push_back(std::move(frame));
  }
  return scan;
}

}  // namespace armeye::sim
