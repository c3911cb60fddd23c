// Bjorkman and Kragic (2010), "Active 3D scene segmentation and detection of unknown objects"
// (ICRA 2010), as the baseline of thesis tables 3.6 and 4.2: three labels (object, dominant
// plane, background) on the work window of the one-click initialisation.
// - object: a Gaussian in (u, v, disparity) image-disparity space, disparity = 1 / z;
// - dominant plane: a plane in 3-D (a plane in disparity space too), found by RANSAC; uniform in
//   the image, Gaussian in the disparity residual to the plane;
// - background: uniform in the image and over the window's disparity range;
// - each label also has a colour histogram; pixels without depth use colour alone;
// - Potts smoothness exp(-|c_i - c_j|^2 / beta) / |q_i - q_j|, beta = 2 <|c_i - c_j|^2>;
// - inference by alpha-expansion with GridMaxFlow, models re-estimated from the labels each
//   iteration (their EM-like loop). The object seed is hard object; the background ring is never
//   object.
#include <algorithm>
#include <cmath>
#include <functional>
#include <random>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "oneclick_internal.hpp"
#include "segment_internal.hpp"

namespace armeye::oneclick_detail {
namespace {

constexpr int kObject = 0, kPlane = 1, kBackground = 2;
constexpr float kHard = 1000.0f;

}  // namespace

Plane FitPlaneRansac(const std::vector<Eigen::Vector3d>& pts, double thr, std::uint32_t seed,
                     const std::function<bool(const Plane&)>& accept, bool refine_each) {
  Plane best;
  if (pts.size() < 3) return best;
  std::mt19937 rng(seed);
  std::uniform_int_distribution<std::size_t> pick(0, pts.size() - 1);
  std::size_t best_in = 0;
  auto count = [&](const Plane& h) {
    std::size_t in = 0;
    for (std::size_t i = 0; i < pts.size(); i += 3) in += std::abs(h.n.dot(pts[i]) + h.d) < thr;
    return in;
  };
  // Least-squares plane of the counted points within thr of h, oriented like h (h when too few).
  auto refit = [&](const Plane& h) {
    Eigen::Vector3d m = Eigen::Vector3d::Zero();
    std::size_t k = 0;
    for (std::size_t i = 0; i < pts.size(); i += 3) {
      if (std::abs(h.n.dot(pts[i]) + h.d) < thr) {
        m += pts[i];
        ++k;
      }
    }
    if (k < 3) return h;
    m /= static_cast<double>(k);
    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (std::size_t i = 0; i < pts.size(); i += 3) {
      if (std::abs(h.n.dot(pts[i]) + h.d) < thr) C += (pts[i] - m) * (pts[i] - m).transpose();
    }
    Plane r;
    r.n = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(C).eigenvectors().col(0);
    if (r.n.dot(h.n) < 0) r.n = -r.n;
    r.d = -r.n.dot(m);
    r.valid = true;
    return r;
  };
  for (int it = 0; it < 200; ++it) {
    const Eigen::Vector3d a = pts[pick(rng)], b = pts[pick(rng)], c = pts[pick(rng)];
    Plane h;
    h.n = (b - a).cross(c - a);
    if (h.n.norm() < 1e-12) continue;
    h.n.normalize();
    h.d = -h.n.dot(a);
    h.valid = true;
    // Locally optimised RANSAC (Chum, Matas and Kittler 2003): a hypothesis from three noisy
    // points of a large plane is tilted, so acceptance tests that count its inliers (the
    // support's share of the ring) judge its least-squares refit instead.
    if (refine_each) h = refit(refit(h));
    if (accept && !accept(h)) continue;
    const std::size_t in = count(h);
    if (in > best_in) {
      best_in = in;
      best = h;
    }
  }
  if (!best.valid) return best;
  // Least-squares refinement on the inliers (kept only if it is still acceptable).
  Eigen::Vector3d m = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> in;
  for (const auto& p : pts) {
    if (std::abs(best.n.dot(p) + best.d) < thr) in.push_back(p);
  }
  if (in.size() < 3) return best;
  for (const auto& p : in) m += p;
  m /= static_cast<double>(in.size());
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& p : in) C += (p - m) * (p - m).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(C);
  Plane refined;
  refined.n = es.eigenvectors().col(0);
  refined.d = -refined.n.dot(m);
  refined.valid = true;
  if (accept && !accept(refined)) {
    // The least-squares normal may come out flipped: try the other orientation too.
    refined.n = -refined.n;
    refined.d = -refined.d;
    if (!accept(refined)) return best;
  }
  return refined;
}

cv::Mat SegmentBk2010(const Window& w, const OneClickOptions& o,
                      std::vector<OneClickIteration>* history) {
  const cv::Size ws = w.rect.size();
  const int n = ws.area();
  const SceneFeatures& f = w.features;
  const cv::Mat& app = f.appearance;
  const int ch = app.channels();
  const PinholeCamera& cam = w.input.camera;
  // Disparity (1/z) and camera points from the raw depth.
  const cv::Mat pts = DepthToPointsCamera(w.input.depth_m, cam);
  std::vector<float> disp(static_cast<std::size_t>(n), 0.0f);
  std::vector<std::uint8_t> has_depth(static_cast<std::size_t>(n), 0);
  float dmin = std::numeric_limits<float>::max(), dmax = 0;
  std::vector<Eigen::Vector3d> all_pts;
  for (int y = 0; y < ws.height; ++y) {
    for (int x = 0; x < ws.width; ++x) {
      const float z = w.input.depth_m.at<float>(y, x);
      if (!IsValidDepth(z)) continue;
      const auto i = static_cast<std::size_t>(y * ws.width + x);
      disp[i] = 1.0f / z;
      has_depth[i] = 1;
      dmin = std::min(dmin, disp[i]);
      dmax = std::max(dmax, disp[i]);
      const cv::Vec3f p = pts.at<cv::Vec3f>(y, x);
      all_pts.emplace_back(p[0], p[1], p[2]);
    }
  }
  const double disp_range = std::max(1e-6, static_cast<double>(dmax - dmin));
  const double log_area = std::log(static_cast<double>(n));
  // Labels: object seed = object; dominant plane inliers = plane; the rest background.
  std::vector<int> label(static_cast<std::size_t>(n), kBackground);
  Plane plane = FitPlaneRansac(all_pts, 2 * o.bk_plane_sigma_m, 4242);
  for (int y = 0; y < ws.height; ++y) {
    for (int x = 0; x < ws.width; ++x) {
      const auto i = static_cast<std::size_t>(y * ws.width + x);
      if (w.object_seed.at<std::uint8_t>(y, x)) {
        label[i] = kObject;
      } else if (plane.valid && has_depth[i]) {
        const cv::Vec3f p = pts.at<cv::Vec3f>(y, x);
        if (std::abs(plane.n.dot(Eigen::Vector3d(p[0], p[1], p[2])) + plane.d) <
            2 * o.bk_plane_sigma_m)
          label[i] = kPlane;
      }
    }
  }
  // Potts weights on the edges of directions 4..7.
  std::vector<float> wgt(static_cast<std::size_t>(n) * 4, 0.0f);
  double sum_d2 = 0;
  int n_e = 0;
  auto cdiff2 = [&](int x, int y, int nx, int ny) {
    const std::uint8_t* a = app.ptr<std::uint8_t>(y) + x * ch;
    const std::uint8_t* b = app.ptr<std::uint8_t>(ny) + nx * ch;
    double s = 0;
    for (int c = 0; c < ch; ++c) s += (double(a[c]) - b[c]) * (double(a[c]) - b[c]);
    return s;
  };
  for (int y = 0; y < ws.height; ++y) {
    for (int x = 0; x < ws.width; ++x) {
      for (int c = 0; c < 4; ++c) {
        const int nx = x + kGridDx[4 + c], ny = y + kGridDy[4 + c];
        if (nx < 0 || ny < 0 || nx >= ws.width || ny >= ws.height) continue;
        sum_d2 += cdiff2(x, y, nx, ny);
        ++n_e;
      }
    }
  }
  const double beta = 2.0 * sum_d2 / std::max(n_e, 1) + 1e-6;
  for (int y = 0; y < ws.height; ++y) {
    for (int x = 0; x < ws.width; ++x) {
      for (int c = 0; c < 4; ++c) {
        const int nx = x + kGridDx[4 + c], ny = y + kGridDy[4 + c];
        if (nx < 0 || ny < 0 || nx >= ws.width || ny >= ws.height) continue;
        wgt[static_cast<std::size_t>(y * ws.width + x) * 4 + static_cast<std::size_t>(c)] =
            static_cast<float>(o.bk_smoothness * std::exp(-cdiff2(x, y, nx, ny) / beta) /
                               segment_detail::kEdgeLengthPx[c]);
      }
    }
  }
  std::vector<float> cost(static_cast<std::size_t>(n) * 3);
  GridMaxFlow<float> solver;
  for (int it = 1; it <= o.bk_iterations; ++it) {
    OneClickIteration h;
    h.iteration = it;
    const std::vector<int> before = label;
    // --- models from the current labels ---
    const int bins = ch == 3 ? o.bk_colour_bins : 4 * o.bk_colour_bins;
    std::vector<segment_detail::AppearanceHistogram> hist;
    for (int l = 0; l < 3; ++l) hist.emplace_back(ch, bins, 0.5);
    Eigen::Vector3d mu = Eigen::Vector3d::Zero();
    Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
    int n_obj = 0;
    std::vector<Eigen::Vector3d> plane_pts;
    for (int y = 0; y < ws.height; ++y) {
      for (int x = 0; x < ws.width; ++x) {
        const auto i = static_cast<std::size_t>(y * ws.width + x);
        hist[static_cast<std::size_t>(label[i])].Add(app.ptr<std::uint8_t>(y) + x * ch);
        if (!has_depth[i]) continue;
        if (label[i] == kObject) {
          const Eigen::Vector3d q(x, y, disp[i]);
          mu += q;
          S += q * q.transpose();
          ++n_obj;
        } else if (label[i] == kPlane) {
          const cv::Vec3f p = pts.at<cv::Vec3f>(y, x);
          plane_pts.emplace_back(p[0], p[1], p[2]);
        }
      }
    }
    for (auto& hh : hist) hh.Finish();
    if (n_obj > 0) {
      mu /= n_obj;
      S = S / n_obj - mu * mu.transpose();
    }
    const double dz_reg = 1e-3 * std::max(mu[2], 1e-3);
    S += Eigen::Vector3d(1.0, 1.0, dz_reg * dz_reg).asDiagonal();
    const Eigen::Matrix3d Si = S.inverse();
    const double log_norm_obj = 0.5 * std::log(std::pow(2 * M_PI, 3) * S.determinant());
    if (plane_pts.size() > 50) {
      const Plane refit =
          FitPlaneRansac(plane_pts, 2 * o.bk_plane_sigma_m, 4242u + static_cast<unsigned>(it));
      if (refit.valid) plane = refit;
    }
    // --- data costs: -ln colour - ln geometry ---
    for (int y = 0; y < ws.height; ++y) {
      for (int x = 0; x < ws.width; ++x) {
        const auto i = static_cast<std::size_t>(y * ws.width + x);
        const std::uint8_t* a = app.ptr<std::uint8_t>(y) + x * ch;
        float* c = &cost[i * 3];
        for (int l = 0; l < 3; ++l) c[l] = hist[static_cast<std::size_t>(l)].NegLog(a);
        if (has_depth[i]) {
          const Eigen::Vector3d q = Eigen::Vector3d(x, y, disp[i]) - mu;
          c[kObject] += static_cast<float>(std::min(0.5 * q.dot(Si * q) + log_norm_obj, 60.0));
          const cv::Vec3f p = pts.at<cv::Vec3f>(y, x);
          double geo_plane = 60.0;
          if (plane.valid) {
            // Disparity residual to the plane along the pixel's ray; sigma_disp = sigma_z / z^2.
            const Eigen::Vector3d ray(p[0] / p[2], p[1] / p[2], 1.0);
            const double den = plane.n.dot(ray);
            if (std::abs(den) > 1e-9) {
              const double zp = -plane.d / den;
              if (zp > 0) {
                const double res = disp[i] - 1.0 / zp;
                const double sd = o.bk_plane_sigma_m / (zp * zp);
                geo_plane = std::min(
                    0.5 * res * res / (sd * sd) + std::log(std::sqrt(2 * M_PI) * sd), 60.0);
              }
            }
          }
          c[kPlane] += static_cast<float>(geo_plane + log_area);
          c[kBackground] += static_cast<float>(std::log(disp_range) + log_area);
          c[kObject] += 0.0f;  // its Gaussian already covers (u, v)
        }
        if (w.object_seed.at<std::uint8_t>(y, x)) {
          c[kPlane] = c[kBackground] = kHard;
          c[kObject] = 0;
        } else if (w.background_seed.at<std::uint8_t>(y, x) || w.outside.at<std::uint8_t>(y, x)) {
          c[kObject] = kHard;
        }
      }
    }
    // Costs relative to the cheapest label keep the float capacities small.
    for (int i = 0; i < n; ++i) {
      float* c = &cost[static_cast<std::size_t>(i) * 3];
      const float m = std::min({c[0], c[1], c[2]});
      for (int l = 0; l < 3; ++l) c[l] = std::min(c[l] - m, kHard);
    }
    // --- alpha-expansion, two sweeps over the labels ---
    for (int sweep = 0; sweep < 2; ++sweep) {
      for (int alpha = 0; alpha < 3; ++alpha) {
        GridGraph8<float> g(ws.width, ws.height);
        std::vector<double> u0(static_cast<std::size_t>(n)), u1(static_cast<std::size_t>(n));
        for (int i = 0; i < n; ++i) {
          const auto si = static_cast<std::size_t>(i);
          u0[si] = cost[si * 3 + static_cast<std::size_t>(label[si])];  // keep
          u1[si] = cost[si * 3 + static_cast<std::size_t>(alpha)];      // switch to alpha
        }
        for (int y = 0; y < ws.height; ++y) {
          for (int x = 0; x < ws.width; ++x) {
            const int i = y * ws.width + x;
            for (int c = 0; c < 4; ++c) {
              const int k = 4 + c;
              const int nx = x + kGridDx[k], ny = y + kGridDy[k];
              if (nx < 0 || ny < 0 || nx >= ws.width || ny >= ws.height) continue;
              const int j = ny * ws.width + nx;
              const double wij = wgt[static_cast<std::size_t>(i) * 4 + static_cast<std::size_t>(c)];
              const int li = label[static_cast<std::size_t>(i)],
                        lj = label[static_cast<std::size_t>(j)];
              const double e00 = li != lj ? wij : 0, e01 = li != alpha ? wij : 0;
              const double e10 = alpha != lj ? wij : 0, e11 = 0;
              // E = e00 + (e10 - e00) x_i + (e11 - e10) x_j + (e01 + e10 - e00 - e11)(1 - x_i) x_j
              const double ci = e10 - e00, cj = e11 - e10;
              (ci > 0 ? u1 : u0)[static_cast<std::size_t>(i)] += std::abs(ci);
              (cj > 0 ? u1 : u0)[static_cast<std::size_t>(j)] += std::abs(cj);
              const double pij = e01 + e10 - e00 - e11;  // >= 0 (Potts is a metric)
              // (1 - x_i) x_j: j on the source side, i on the sink side: the arc j -> i.
              g.arc_cap[static_cast<std::size_t>(j) * 8 +
                        static_cast<std::size_t>(GridReverse(k))] +=
                  static_cast<float>(std::max(pij, 0.0));
            }
          }
        }
        for (int i = 0; i < n; ++i) {
          const auto si = static_cast<std::size_t>(i);
          const double m = std::min(u0[si], u1[si]);
          g.source_cap[si] = static_cast<float>(u0[si] - m);
          g.sink_cap[si] = static_cast<float>(u1[si] - m);
        }
        solver.Solve(g);
        const auto& side = solver.SourceSide();
        for (int i = 0; i < n; ++i) {
          if (side[static_cast<std::size_t>(i)]) label[static_cast<std::size_t>(i)] = alpha;
        }
      }
    }
    int changed = 0, obj_px = 0;
    double energy = 0;
    for (int i = 0; i < n; ++i) {
      const auto si = static_cast<std::size_t>(i);
      changed += (label[si] == kObject) != (before[si] == kObject);
      obj_px += label[si] == kObject;
      energy += cost[si * 3 + static_cast<std::size_t>(label[si])];
    }
    for (int y = 0; y < ws.height; ++y) {
      for (int x = 0; x < ws.width; ++x) {
        for (int c = 0; c < 4; ++c) {
          const int nx = x + kGridDx[4 + c], ny = y + kGridDy[4 + c];
          if (nx < 0 || ny < 0 || nx >= ws.width || ny >= ws.height) continue;
          if (label[static_cast<std::size_t>(y * ws.width + x)] !=
              label[static_cast<std::size_t>(ny * ws.width + nx)])
            energy +=
                wgt[static_cast<std::size_t>(y * ws.width + x) * 4 + static_cast<std::size_t>(c)];
        }
      }
    }
    h.object_px = obj_px;
    h.changed_px = changed;
    h.energy = energy;
    if (history) history->push_back(h);
    if (changed < o.converged_fraction * std::max(obj_px, 1)) break;
  }
  cv::Mat mask(ws, CV_8U, cv::Scalar(0));
  for (int y = 0; y < ws.height; ++y) {
    for (int x = 0; x < ws.width; ++x) {
      if (label[static_cast<std::size_t>(y * ws.width + x)] == kObject)
        mask.at<std::uint8_t>(y, x) = 255;
    }
  }
  return KeepAnchoredComponents(mask, w.object_seed);
}

}  // namespace armeye::oneclick_detail
