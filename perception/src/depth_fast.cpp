// The default depth method: multi-view plane sweep over inverse depth with the known poses,
// census costs fused over the best k views, 8-path semi-global aggregation on the coarsest level,
// parabola sub-plane refinement, coarse-to-fine band refinement, a left-right check for two-view
// scans, speckle removal and background-side hole filling, full-resolution edge resolution and
// sub-pixel refinement on normalised intensities, and untextured regions filled from the plane
// their edges agree on.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <random>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "depth_internal.hpp"

namespace armeye::depth_internal {
namespace {

constexpr int kCensusRadius = 3;      // 7x7 window, 48 bits
constexpr int kCostScale = 4;         // cost = kCostScale * mean Hamming distance
constexpr int kMaxViews = 32;         // views fused per pixel
constexpr float kNoViewCost = 24.0f;  // mean Hamming when no view sees the point (chance level)
constexpr int kEdgeRadiusPx = 10;     // full-resolution reach of ResolveEdges
constexpr float kEdgeMargin = 0.8f;  // ... whose candidates must cost at most this share of the own
constexpr double kResolvablePixels = 0.5;  // image motion a depth change must cause (px)
constexpr float kFlatContrast = 0.3f;      // 7x7 intensity std (8-bit) below which nothing matches
constexpr float kTexturedContrast = 1.2f;  // ... above kFlatContrast + this, full confidence
// FillFlatRegionsFromPlanes:
constexpr float kFlatRegionContrast = 1.0f;    // full-resolution 7x7 intensity std (8-bit) below it
constexpr double kFlatRegionMinShare = 0.005;  // smallest region filled, share of the image
constexpr int kFlatBandPx = 5;                 // width of the band of pixels around a region
constexpr double kPlaneInlierRelative = 0.02;  // band pixel on the plane: |rho - plane| <= 2 % rho
constexpr double kPlaneMinInlierShare = 0.5;   // ... for at least this share of the band
constexpr float kPlaneFillConfidence = 0.2f;   // a guess from the region's edges, below 0.3

/// A census-transformed image: bit i of a pixel is set when neighbour i is darker than the centre.
struct CensusImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint64_t> code;
};

CensusImage Census(const cv::Mat& gray) {
  CensusImage c;
  c.width = gray.cols;
  c.height = gray.rows;
  c.code.assign(gray.total(), 0);
  cv::Mat padded;
  cv::copyMakeBorder(gray, padded, kCensusRadius, kCensusRadius, kCensusRadius, kCensusRadius,
                     cv::BORDER_REPLICATE);
  cv::parallel_for_(cv::Range(0, gray.rows), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      std::uint64_t* out = &c.code[static_cast<std::size_t>(y) * gray.cols];
      for (int x = 0; x < gray.cols; ++x) {
        const std::uint8_t centre = padded.at<std::uint8_t>(y + kCensusRadius, x + kCensusRadius);
        std::uint64_t bits = 0;
        for (int dy = -kCensusRadius; dy <= kCensusRadius; ++dy) {
          const std::uint8_t* row = padded.ptr<std::uint8_t>(y + kCensusRadius + dy) + x;
          for (int dx = 0; dx <= 2 * kCensusRadius; ++dx) {
            if (dy == 0 && dx == kCensusRadius) continue;
            bits = (bits << 1) | (row[dx] < centre ? 1u : 0u);
          }
        }
        out[x] = bits;
      }
    }
  });
  return c;
}

/// One pyramid level: camera, reference gray image and census of every frame.
struct Level {
  PinholeCamera camera;
  cv::Mat ref_gray;
  std::vector<CensusImage> census;  // per frame (empty for frames not used)
};

/// Where a reference pixel lands in view j at inverse depth rho: x_j ~ M (u, v, 1) + rho b,
/// with M = K R_j_ref K^-1 and b = K t_j_ref (the plane-induced homography of a fronto-parallel
/// plane at depth 1/rho).
struct ViewGeometry {
  Eigen::Matrix3f M;
  Eigen::Vector3f b;
  const CensusImage* census = nullptr;
};

std::vector<ViewGeometry> Geometry(const PreparedScan& p, const Level& level,
                                   const std::vector<int>& views) {
  const Eigen::Matrix3d K = level.camera.KEigen();
  std::vector<ViewGeometry> g;
  for (int j : views) {
    const Eigen::Isometry3d T_j_ref = p.T_ref_frame[static_cast<std::size_t>(j)].inverse();
    ViewGeometry v;
    v.M = (K * T_j_ref.linear() * K.inverse()).cast<float>();
    v.b = (K * T_j_ref.translation()).cast<float>();
    // The sub-pixel stage builds geometry for a level without census images: no pointer then.
    const auto jj = static_cast<std::size_t>(j);
    v.census = jj < level.census.size() ? &level.census[jj] : nullptr;
    g.push_back(v);
  }
  return g;
}

// The loader's ifunc resolver of target_clones runs before ThreadSanitizer's runtime is up and
// crashes an instrumented process at start; a TSan build takes the baseline ISA only.
#if defined(__SANITIZE_THREAD__)
#define ARMEYE_POPCNT_CLONES
#else
#define ARMEYE_POPCNT_CLONES __attribute__((target_clones("popcnt", "default")))
#endif

/// The rows [y0, y1) of SweepCosts. Compiled for popcnt as well as the baseline ISA; the
/// loader picks the version the CPU supports.
ARMEYE_POPCNT_CLONES void SweepRows(const CensusImage& ref, const std::vector<ViewGeometry>& views,
                                    const cv::Mat& base, float rho0, float step, int D, int best_k,
                                    int y0, int y1, std::uint16_t* C) {
  const int W = ref.width;
  const int V = static_cast<int>(views.size());
  std::vector<std::uint8_t> cost(static_cast<std::size_t>(D) * V);  // [k][v], 255 = unseen
  for (int y = y0; y < y1; ++y) {
    for (int x = 0; x < W; ++x) {
      const std::uint64_t r = ref.code[static_cast<std::size_t>(y) * W + x];
      const float b0 = base.empty() ? rho0 : base.at<float>(y, x);
      for (int v = 0; v < V; ++v) {
        const ViewGeometry& g = views[static_cast<std::size_t>(v)];
        const float ax = g.M(0, 0) * x + g.M(0, 1) * y + g.M(0, 2);
        const float ay = g.M(1, 0) * x + g.M(1, 1) * y + g.M(1, 2);
        const float az = g.M(2, 0) * x + g.M(2, 1) * y + g.M(2, 2);
        const CensusImage& cj = *g.census;
        const float wmax = static_cast<float>(cj.width) - 0.5f;
        const float hmax = static_cast<float>(cj.height) - 0.5f;
        const std::uint64_t* codes = cj.code.data();
        for (int k = 0; k < D; ++k) {
          const float rho = b0 + static_cast<float>(k) * step;
          const float z = az + rho * g.b.z();
          std::uint8_t c = 255;
          if (z > 1e-6f) {
            const float inv = 1.0f / z;
            const float u = (ax + rho * g.b.x()) * inv + 0.5f;
            const float w = (ay + rho * g.b.y()) * inv + 0.5f;
            if (u >= 0.0f && w >= 0.0f && u < wmax + 0.5f && w < hmax + 0.5f) {
              const std::size_t idx = static_cast<std::size_t>(static_cast<int>(w)) * cj.width +
                                      static_cast<std::size_t>(static_cast<int>(u));
              c = static_cast<std::uint8_t>(__builtin_popcountll(r ^ codes[idx]));
            }
          }
          cost[static_cast<std::size_t>(k) * V + v] = c;
        }
      }
      std::uint16_t* out = C + (static_cast<std::size_t>(y) * W + x) * D;
      for (int k = 0; k < D; ++k) {
        const std::uint8_t* cv = &cost[static_cast<std::size_t>(k) * V];
        std::array<std::uint8_t, kMaxViews> best;
        int n = 0;
        for (int v = 0; v < V; ++v) {
          if (cv[v] == 255) continue;
          int i = n++;  // insertion into the sorted list of the n smallest so far
          while (i > 0 && best[static_cast<std::size_t>(i - 1)] > cv[v]) {
            best[static_cast<std::size_t>(i)] = best[static_cast<std::size_t>(i - 1)];
            --i;
          }
          best[static_cast<std::size_t>(i)] = cv[v];
        }
        // Views that do not see the point count as chance-level matches, so hypotheses that
        // leave the other images are not favoured over ones that stay inside them.
        const int m = std::min(n, best_k);
        int sum = static_cast<int>(kNoViewCost) * (best_k - m);
        for (int i = 0; i < m; ++i) sum += best[static_cast<std::size_t>(i)];
        const int value = (sum * kCostScale + best_k / 2) / best_k;
        out[k] = static_cast<std::uint16_t>(value);
      }
    }
  }
}

/// Matching costs C[(y W + x) D + k] (uint16, kCostScale x mean of the best_k view Hamming
/// distances; kNoViewCost where no view sees the point) for rho = base(x, y) + k step,
/// k = 0..D-1. base is a CV_32F map or, when empty, the constant rho0.
std::vector<std::uint16_t> SweepCosts(const Level& level, const std::vector<ViewGeometry>& views,
                                      const cv::Mat& base, float rho0, float step, int D,
                                      int best_k) {
  const int W = level.camera.width, H = level.camera.height;
  std::vector<std::uint16_t> C(static_cast<std::size_t>(W) * H * D);
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& rows) {
    SweepRows(level.census[0], views, base, rho0, step, D, best_k, rows.start, rows.end, C.data());
  });
  return C;
}

/// Semi-global aggregation (Hirschmueller 2008) over 8 paths of the cost volume C (W x H x D):
/// returns S = sum over paths of L_r, with L_r(p, d) = C(p, d) + min(L_r(p-r, d),
/// L_r(p-r, d+-1) + P1, min_k L_r(p-r, k) + P2') - min_k L_r(p-r, k), where P2' shrinks across
/// intensity edges of the reference image. The forward (top-down) and backward (bottom-up) four
/// paths run as two parallel tasks.
/// One path step for all D labels: L = c + min(Lp, Lp -+ 1 + P1, min_p + p2) - min_p; returns
/// min L. Lp is padded: Lp[-1] and Lp[D] hold a large value. Written for auto-vectorisation.
inline std::int16_t PathStep(const std::int16_t* c, const std::int16_t* Lp, std::int16_t min_p,
                             std::int16_t p1, std::int16_t p2, int D, std::int16_t* L) {
  const std::int16_t jump = static_cast<std::int16_t>(min_p + p2);
  std::int16_t mn = std::numeric_limits<std::int16_t>::max();
  for (int d = 0; d < D; ++d) {
    const std::int16_t near = static_cast<std::int16_t>(std::min(Lp[d - 1], Lp[d + 1]) + p1);
    const std::int16_t best = std::min(std::min(Lp[d], near), jump);
    L[d] = static_cast<std::int16_t>(c[d] + best - min_p);
    mn = std::min(mn, L[d]);
  }
  return mn;
}

std::vector<std::uint16_t> Sgm(const std::vector<std::uint16_t>& C_in, const cv::Mat& gray, int W,
                               int H, int D, int P1, int P2) {
  // Costs are < 2^15 (kCostScale * 48), so the volume is read as int16.
  const std::int16_t* C = reinterpret_cast<const std::int16_t*>(C_in.data());
  std::vector<std::uint16_t> S_fwd(C_in.size()), S_bwd(C_in.size());
  const std::int16_t p1 = static_cast<std::int16_t>(P1);
  constexpr std::int16_t kPad = 16000;
  auto pass = [&](bool forward, std::vector<std::uint16_t>& S) {
    // Four paths per pass: the horizontal one along the scan, and three from the previous row
    // (predecessor columns x + dir, x, x - dir).
    const int dir = forward ? 1 : -1;
    const std::size_t stride = static_cast<std::size_t>(D) + 2;
    std::vector<std::int16_t> prev[3], cur[3];
    std::vector<std::int16_t> prev_min[3], cur_min[3];
    for (int r = 0; r < 3; ++r) {
      prev[r].assign(stride * W, kPad);
      cur[r].assign(stride * W, kPad);
      prev_min[r].assign(static_cast<std::size_t>(W), 0);
      cur_min[r].assign(static_cast<std::size_t>(W), 0);
    }
    std::vector<std::int16_t> h0(stride, kPad), h1(stride, kPad);
    std::int16_t* Lh = h0.data() + 1;
    std::int16_t* Lh_new = h1.data() + 1;
    auto p2_between = [&](std::uint8_t a, std::uint8_t b) {
      const int di = std::abs(static_cast<int>(a) - static_cast<int>(b));
      return static_cast<std::int16_t>(std::max(P1 + 1, P2 * 16 / (16 + di)));
    };
    for (int step = 0; step < H; ++step) {
      const int y = forward ? step : H - 1 - step;
      const int yp = y - dir;
      const bool has_prev_row = yp >= 0 && yp < H;
      const std::uint8_t* g = gray.ptr<std::uint8_t>(y);
      const std::uint8_t* gp = has_prev_row ? gray.ptr<std::uint8_t>(yp) : nullptr;
      std::int16_t min_h = 0;
      for (int s = 0; s < W; ++s) {
        const int x = forward ? s : W - 1 - s;
        const std::int16_t* c = C + (static_cast<std::size_t>(y) * W + x) * D;
        std::uint16_t* out = &S[(static_cast<std::size_t>(y) * W + x) * D];
        if (s == 0) {
          min_h = std::numeric_limits<std::int16_t>::max();
          for (int d = 0; d < D; ++d) {
            Lh_new[d] = c[d];
            min_h = std::min(min_h, c[d]);
          }
        } else {
          min_h = PathStep(c, Lh, min_h, p1, p2_between(g[x], g[x - dir]), D, Lh_new);
        }
        std::swap(Lh, Lh_new);
        for (int d = 0; d < D; ++d) out[d] = static_cast<std::uint16_t>(Lh[d]);
        for (int r = 0; r < 3; ++r) {
          const int xp = x + (1 - r) * dir;
          std::int16_t* L = cur[r].data() + stride * x + 1;
          std::int16_t mn;
          if (!has_prev_row || xp < 0 || xp >= W) {
            mn = std::numeric_limits<std::int16_t>::max();
            for (int d = 0; d < D; ++d) {
              L[d] = c[d];
              mn = std::min(mn, c[d]);
            }
          } else {
            mn = PathStep(c, prev[r].data() + stride * xp + 1,
                          prev_min[r][static_cast<std::size_t>(xp)], p1, p2_between(g[x], gp[xp]),
                          D, L);
          }
          cur_min[r][static_cast<std::size_t>(x)] = mn;
          for (int d = 0; d < D; ++d) out[d] = static_cast<std::uint16_t>(out[d] + L[d]);
        }
      }
      for (int r = 0; r < 3; ++r) {
        std::swap(prev[r], cur[r]);
        std::swap(prev_min[r], cur_min[r]);
      }
    }
  };
  cv::parallel_for_(cv::Range(0, 2), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) pass(i == 0, i == 0 ? S_fwd : S_bwd);
  });
  for (std::size_t i = 0; i < S_fwd.size(); ++i)
    S_fwd[i] = static_cast<std::uint16_t>(S_fwd[i] + S_bwd[i]);
  return S_fwd;
}

/// Winner-take-all with parabola refinement over a cost volume (any aggregation). Writes the
/// sub-plane index (CV_32F) and a confidence in [0, 1] from the uniqueness of the minimum (the
/// relative margin to the best cost outside the winner's neighbourhood) and the curve's
/// curvature there.
template <typename T>
void WinnerTakeAll(const std::vector<T>& S, int W, int H, int D, cv::Mat* index, cv::Mat* conf) {
  *index = cv::Mat(H, W, CV_32F);
  *conf = cv::Mat(H, W, CV_32F);
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      for (int x = 0; x < W; ++x) {
        const T* s = &S[(static_cast<std::size_t>(y) * W + x) * D];
        int best = 0;
        for (int d = 1; d < D; ++d)
          if (s[d] < s[best]) best = d;
        double second = std::numeric_limits<double>::infinity();
        for (int d = 0; d < D; ++d)
          if (std::abs(d - best) > 1) second = std::min(second, static_cast<double>(s[d]));
        double offset = 0.0, curvature = 0.0;
        if (best > 0 && best + 1 < D) {
          const double l = s[best - 1], c = s[best], r = s[best + 1];
          const double den = l - 2.0 * c + r;
          if (den > 0.0) offset = std::clamp(0.5 * (l - r) / den, -0.5, 0.5);
          curvature = den;
        }
        const double c = static_cast<double>(s[best]);
        const double uniq = std::isfinite(second) ? (second - c) / std::max(c, 1.0) : 1.0;
        const double curv = curvature / std::max(c, 1.0);
        double q = std::min(1.0, uniq / 0.15) * std::min(1.0, 0.25 + curv / 0.05);
        if (best == 0 || best == D - 1) q = 0.0;  // at an end of the range: out of it, or lost
        index->at<float>(y, x) = static_cast<float>(best + offset);
        conf->at<float>(y, x) = static_cast<float>(std::clamp(q, 0.0, 1.0));
      }
    }
  });
}

/// Builds pyramid levels 0..top for the frames in `frames` (always including the reference).
std::vector<Level> BuildPyramid(const PreparedScan& p, const std::vector<int>& frames, int top) {
  std::vector<Level> levels(static_cast<std::size_t>(top) + 1);
  std::vector<cv::Mat> imgs(p.gray.size());
  for (int j : frames) imgs[static_cast<std::size_t>(j)] = p.gray[static_cast<std::size_t>(j)];
  PinholeCamera cam = p.camera;
  for (int l = 0; l <= top; ++l) {
    Level& L = levels[static_cast<std::size_t>(l)];
    if (l > 0) {
      cam = cam.Scaled(0.5);
      for (int j : frames) {
        cv::Mat down;
        cv::pyrDown(imgs[static_cast<std::size_t>(j)], down, cv::Size(cam.width, cam.height));
        imgs[static_cast<std::size_t>(j)] = down;
      }
    }
    L.camera = cam;
    L.ref_gray = imgs[static_cast<std::size_t>(p.reference)];
    L.census.resize(p.gray.size() + 1);
    if (l == 0 && top > 0) continue;  // level 0 is refined on intensities, not census
    // Slot 0 is the reference; slot j + 1 frame j (so SweepCosts finds the reference at 0).
    L.census[0] = Census(L.ref_gray);
    for (int j : frames)
      if (j != p.reference)
        L.census[static_cast<std::size_t>(j) + 1] = Census(imgs[static_cast<std::size_t>(j)]);
  }
  return levels;
}

/// The sweep plan: the coarsest level, the number of planes there and the inverse-depth step.
struct Plan {
  int level = 0;
  int planes = 0;
  double rho_min = 0.0, rho_max = 0.0, step = 0.0;
};

Plan MakePlan(const PreparedScan& p, const std::vector<int>& views, double lo_m, double hi_m,
              const DepthOptions& o) {
  Plan plan;
  plan.rho_min = 1.0 / hi_m;
  plan.rho_max = 1.0 / lo_m;
  double span = 1.0;
  for (int j : views) span = std::max(span, DisparitySpanPx(p, j, plan.rho_min, plan.rho_max));
  const double pixels = static_cast<double>(p.camera.width) * p.camera.height;
  for (plan.level = 0;; ++plan.level) {
    const double s = std::pow(0.5, plan.level);
    const int planes = std::max(16, static_cast<int>(std::ceil(span * s)) + 1);
    const double evals = pixels * s * s * planes * static_cast<double>(views.size());
    const bool small = p.camera.width * s < 80 || p.camera.height * s < 60;
    if ((planes <= o.max_planes && evals <= o.max_sweep_evaluations) ||
        plan.level >= o.max_pyramid_levels || small) {
      plan.planes = std::min(planes, o.max_planes);
      break;
    }
  }
  plan.step = (plan.rho_max - plan.rho_min) / (plan.planes - 1);
  return plan;
}

/// The local mean and standard deviation of an 8-bit image over window x window pixels (box
/// filter, OpenCV's default border), and the image itself as CV_32F (any output may be null).
void LocalMeanStd(const cv::Mat& gray, int window, cv::Mat* image_f, cv::Mat* mean, cv::Mat* sd) {
  cv::Mat g, m, sq, s;
  gray.convertTo(g, CV_32F);
  const cv::Size win(window, window);
  cv::boxFilter(g, m, CV_32F, win);
  cv::boxFilter(g.mul(g), sq, CV_32F, win);
  cv::sqrt(cv::max(sq - m.mul(m), 0.0f), s);
  if (image_f) *image_f = g;
  if (mean) *mean = m;
  if (sd) *sd = s;
}

/// Inverse depth (CV_32F) and confidence on one level, the coarsest: sweep + SGM + WTA.
void CoarseSweep(const PreparedScan& p, const Level& level, const std::vector<int>& views,
                 const Plan& plan, const DepthOptions& o, cv::Mat* rho, cv::Mat* conf,
                 StageTimer* timer) {
  const int W = level.camera.width, H = level.camera.height, D = plan.planes;
  const auto geometry = Geometry(p, level, views);
  std::vector<ViewGeometry> g = geometry;
  for (std::size_t i = 0; i < g.size(); ++i)
    g[i].census = &level.census[static_cast<std::size_t>(views[i]) + 1];
  const int best_k = std::max(
      1, static_cast<int>(std::ceil(o.best_view_fraction * static_cast<double>(views.size()))));
  const auto C = SweepCosts(level, g, cv::Mat(), static_cast<float>(plan.rho_min),
                            static_cast<float>(plan.step), D, best_k);
  if (timer) timer->Mark("sweep");
  const auto S =
      Sgm(C, level.ref_gray, W, H, D, static_cast<int>(std::lround(o.sgm_p1 * kCostScale)),
          static_cast<int>(std::lround(o.sgm_p2 * kCostScale)));
  if (timer) timer->Mark("sgm");
  cv::Mat index;
  WinnerTakeAll(S, W, H, D, &index, conf);
  *rho = index * plan.step + plan.rho_min;
  // Untextured pixels: census bits there are sensor noise and the aggregated winner is only a
  // guess propagated from elsewhere; confidence falls with the local contrast.
  cv::Mat sd;
  LocalMeanStd(level.ref_gray, 2 * kCensusRadius + 1, nullptr, nullptr, &sd);
  cv::Mat texture = cv::min(cv::max((sd - kFlatContrast) / kTexturedContrast, 0.0f), 1.0f);
  *conf = conf->mul(texture);
}

/// Refines an inverse-depth map on a finer level: a band of 2R+1 hypotheses around the upsampled
/// estimate, costs box-aggregated over 5x5 pixels, winner plus parabola.
void RefineLevel(const PreparedScan& p, const Level& level, const std::vector<int>& views,
                 double step, int best_k, cv::Mat* rho, cv::Mat* conf) {
  constexpr int R = 3, D = 2 * R + 1;
  const int W = level.camera.width, H = level.camera.height;
  cv::Mat up_rho, up_conf;
  cv::resize(*rho, up_rho, cv::Size(W, H), 0, 0, cv::INTER_NEAREST);
  cv::resize(*conf, up_conf, cv::Size(W, H), 0, 0, cv::INTER_LINEAR);
  std::vector<ViewGeometry> g = Geometry(p, level, views);
  for (std::size_t i = 0; i < g.size(); ++i)
    g[i].census = &level.census[static_cast<std::size_t>(views[i]) + 1];
  const cv::Mat base = up_rho - static_cast<float>(R * step);
  const auto C = SweepCosts(level, g, base, 0.0f, static_cast<float>(step), D, best_k);
  // Box aggregation of each hypothesis slice.
  std::vector<float> A(C.size());
  cv::parallel_for_(cv::Range(0, D), [&](const cv::Range& ks) {
    cv::Mat slice(H, W, CV_32F), agg;
    for (int k = ks.start; k < ks.end; ++k) {
      for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
          slice.at<float>(y, x) = C[(static_cast<std::size_t>(y) * W + x) * D + k];
      cv::boxFilter(slice, agg, CV_32F, cv::Size(5, 5), cv::Point(-1, -1), true,
                    cv::BORDER_REPLICATE);
      for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
          A[(static_cast<std::size_t>(y) * W + x) * D + k] = agg.at<float>(y, x);
    }
  });
  cv::Mat index, local_conf;
  WinnerTakeAll(A, W, H, D, &index, &local_conf);
  *rho = base + index * step;
  // A winner at the band's end means the coarse estimate was off: keep it but trust it less.
  *conf = up_conf.mul(0.5 + 0.5 * local_conf);
}

/// Intensity normalised by its local 5x5 mean and contrast: (I - mean) / (std + 2), so that
/// gain and offset changes between frames (auto exposure) cancel.
cv::Mat NormalizedIntensity(const cv::Mat& gray) {
  cv::Mat g, mean, sd;
  LocalMeanStd(gray, 5, &g, &mean, &sd);
  return (g - mean) / (sd + 2.0f);
}

/// Normalised full-resolution images of the reference and the matched views, with geometry.
struct SubpixelInputs {
  cv::Mat ref;
  std::vector<cv::Mat> views;
  std::vector<ViewGeometry> geometry;
};

SubpixelInputs MakeSubpixelInputs(const PreparedScan& p, const std::vector<int>& views) {
  SubpixelInputs in;
  Level level;
  level.camera = p.camera;
  in.geometry = Geometry(p, level, views);
  in.ref = NormalizedIntensity(p.gray[static_cast<std::size_t>(p.reference)]);
  in.views.resize(views.size());
  cv::parallel_for_(cv::Range(0, static_cast<int>(views.size())), [&](const cv::Range& r) {
    for (int i = r.start; i < r.end; ++i)
      in.views[static_cast<std::size_t>(i)] =
          NormalizedIntensity(p.gray[static_cast<std::size_t>(views[static_cast<std::size_t>(i)])]);
  });
  return in;
}

/// Per-pixel matching cost of the hypotheses rho(x, y) + offsets[k] on full-resolution
/// intensities: the mean of the best k views' absolute differences of bilinearly sampled
/// normalised intensities, views that do not see the point at a fixed penalty. Only pixels where
/// `mask` is set are evaluated (an empty mask = all); the others get 0.
template <int K>
void PixelCosts(const SubpixelInputs& in, const cv::Mat& rho, const std::array<float, K>& offsets,
                int best_k, const cv::Mat& mask, std::array<cv::Mat, K>* cost) {
  const int W = in.ref.cols, H = in.ref.rows, V = static_cast<int>(in.views.size());
  constexpr float kUnseen = 1.5f;
  for (auto& c : *cost) c = cv::Mat::zeros(H, W, CV_32F);
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& rows) {
    std::vector<float> per(static_cast<std::size_t>(V) * K);
    std::array<int, K> n{};
    for (int y = rows.start; y < rows.end; ++y) {
      const std::uint8_t* m = mask.empty() ? nullptr : mask.ptr<std::uint8_t>(y);
      for (int x = 0; x < W; ++x) {
        if (m && !m[x]) continue;
        const float r0 = rho.at<float>(y, x);
        const float fr = in.ref.at<float>(y, x);
        std::fill(n.begin(), n.end(), 0);
        for (int v = 0; v < V; ++v) {
          const ViewGeometry& g = in.geometry[static_cast<std::size_t>(v)];
          const float ax = g.M(0, 0) * x + g.M(0, 1) * y + g.M(0, 2);
          const float ay = g.M(1, 0) * x + g.M(1, 1) * y + g.M(1, 2);
          const float az = g.M(2, 0) * x + g.M(2, 1) * y + g.M(2, 2);
          const cv::Mat& o = in.views[static_cast<std::size_t>(v)];
          for (int k = 0; k < K; ++k) {
            const float r = r0 + offsets[static_cast<std::size_t>(k)];
            const float z = az + r * g.b.z();
            if (!(z > 1e-6f)) continue;
            const float u = (ax + r * g.b.x()) / z, w = (ay + r * g.b.y()) / z;
            if (!(u >= 0.0f && w >= 0.0f && u <= W - 1.001f && w <= H - 1.001f)) continue;
            const int u0 = static_cast<int>(u), w0 = static_cast<int>(w);
            const float du = u - u0, dw = w - w0;
            const float* row0 = o.ptr<float>(w0);
            const float* row1 = o.ptr<float>(w0 + 1);
            const float s = (row0[u0] * (1 - du) + row0[u0 + 1] * du) * (1 - dw) +
                            (row1[u0] * (1 - du) + row1[u0 + 1] * du) * dw;
            per[static_cast<std::size_t>(k) * V + n[static_cast<std::size_t>(k)]++] =
                std::abs(fr - s);
          }
        }
        for (int k = 0; k < K; ++k) {
          float* first = &per[static_cast<std::size_t>(k) * V];
          const int nk = n[static_cast<std::size_t>(k)];
          const int mk = std::min(nk, best_k);
          if (mk < nk) std::nth_element(first, first + mk, first + nk);
          float sum = kUnseen * static_cast<float>(best_k - mk);
          for (int i = 0; i < mk; ++i) sum += first[i];
          (*cost)[static_cast<std::size_t>(k)].template at<float>(y, x) =
              sum / static_cast<float>(best_k);
        }
      }
    }
  });
}

/// Sub-pixel refinement on full-resolution intensities: for each pixel, costs at rho - h, rho,
/// rho + h (PixelCosts), aggregated over 5x5 pixels along the per-pixel hypotheses (so the window
/// follows slanted surfaces), then the minimum of an equiangular fit (moved at most h). Census
/// with nearest sampling alone locks depths to whole plane steps; this removes it.
void SubpixelRefine(const SubpixelInputs& in, double h, int best_k, cv::Mat* rho) {
  const int W = in.ref.cols, H = in.ref.rows;
  const float hf = static_cast<float>(h);
  std::array<cv::Mat, 3> cost;
  PixelCosts<3>(in, *rho, {-hf, 0.0f, hf}, best_k, cv::Mat(), &cost);
  for (auto& c : cost) cv::boxFilter(c, c, CV_32F, cv::Size(5, 5));
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const float l = cost[0].at<float>(y, x), c = cost[1].at<float>(y, x),
                  r = cost[2].at<float>(y, x);
      // Equiangular (V) fit: absolute-difference costs are V-shaped about their minimum, and a
      // parabola through them is biased toward the middle sample.
      const float den = 2.0f * (std::max(l, r) - c);
      if (den > 1e-6f) rho->at<float>(y, x) += hf * std::clamp((l - r) / den, -1.0f, 1.0f);
    }
}

/// Sharpens depth edges on full-resolution intensities. The coarse levels match with windows of
/// up to 28 full-resolution pixels, so a nearer surface spreads over the farther one next to it
/// (foreground fattening) by up to half that. Where the inverse depth within `radius` pixels along
/// the dominant epipolar direction spans more than 2 h, the farthest and the nearest value there
/// compete with the pixel's own on PixelCosts aggregated over 5x5 pixels; one wins when it costs
/// at most kEdgeMargin of the own (SubpixelRefine then removes what is left of a step). The 5x5
/// window and the best-k views (the ones that see past the occluder) keep the edge within about 2
/// pixels of the true one.
void ResolveEdges(const SubpixelInputs& in, double h, int best_k, bool along_rows, int radius,
                  cv::Mat* rho) {
  const cv::Size ksize = along_rows ? cv::Size(2 * radius + 1, 1) : cv::Size(1, 2 * radius + 1);
  const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_RECT, ksize);
  cv::Mat lo, hi;
  cv::erode(*rho, lo, kernel);
  cv::dilate(*rho, hi, kernel);
  const cv::Mat edge = (hi - lo) > static_cast<float>(2.0 * h);
  if (cv::countNonZero(edge) == 0) return;
  cv::Mat support;
  cv::dilate(edge, support, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(5, 5)));
  cv::Mat best_cost(rho->size(), CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
  cv::Mat best_rho = rho->clone();
  const std::array<const cv::Mat*, 3> candidates = {rho, &lo, &hi};
  for (std::size_t ci = 0; ci < candidates.size(); ++ci) {
    const cv::Mat& candidate = *candidates[ci];
    const float factor = ci == 0 ? 1.0f : kEdgeMargin;
    std::array<cv::Mat, 1> cost;
    PixelCosts<1>(in, candidate, {0.0f}, best_k, support, &cost);
    cv::boxFilter(cost[0], cost[0], CV_32F, cv::Size(5, 5));
    for (int y = 0; y < rho->rows; ++y) {
      const std::uint8_t* e = edge.ptr<std::uint8_t>(y);
      const float* c = cost[0].ptr<float>(y);
      const float* r = candidate.ptr<float>(y);
      float* bc = best_cost.ptr<float>(y);
      float* br = best_rho.ptr<float>(y);
      for (int x = 0; x < rho->cols; ++x)
        if (e[x] && c[x] < bc[x] * factor) {
          bc[x] = c[x];
          br[x] = r[x];
        }
    }
  }
  *rho = best_rho;
}

/// Fills untextured regions with the plane their edges agree on. Where the full-resolution 7x7
/// intensity contrast stays below kFlatRegionContrast grey levels (a white wall, a cabinet front in
/// a compressed image) no view constrains the depth: what SGM propagated there is fronto-parallel
/// and comes from whichever side wins the paths. Each such region of at least kFlatRegionMinShare
/// of the image is bounded by a band (kFlatBandPx wide) of textured pixels with a confident
/// estimate; when at least kPlaneMinInlierShare of that band lies on one plane in inverse depth
/// (rho = a u + b v + c, exact for a plane seen by a pinhole camera; RANSAC with a fixed seed,
/// then least squares on its inliers), the region is a planar face seen through its edges and
/// takes that plane, with confidence kPlaneFillConfidence. Regions whose band disagrees keep their
/// estimate. Images whose flat surfaces carry sensor noise above the threshold have no such region
/// and are unchanged. Returns the number of pixels filled.
int FillFlatRegionsFromPlanes(const cv::Mat& gray, double rho_lo, double rho_hi, cv::Mat* rho,
                              cv::Mat* conf, cv::Mat* valid_f) {
  const int W = gray.cols, H = gray.rows;
  cv::Mat sd;
  LocalMeanStd(gray, 7, nullptr, nullptr, &sd);
  const cv::Mat flat = sd < kFlatRegionContrast;
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(flat, labels, stats, centroids, 8, CV_32S);
  const cv::Mat band_ok = (~flat) & (*valid_f > 0.5f) & (*conf >= 0.3f) & (*rho > 0.0f);
  const cv::Mat disk = cv::getStructuringElement(
      cv::MORPH_ELLIPSE, cv::Size(2 * kFlatBandPx + 1, 2 * kFlatBandPx + 1));
  std::mt19937 random(12345);
  int filled = 0;
  for (int k = 1; k < n; ++k) {
    if (stats.at<int>(k, cv::CC_STAT_AREA) < kFlatRegionMinShare * W * H) continue;
    const cv::Rect box = cv::Rect(stats.at<int>(k, cv::CC_STAT_LEFT) - kFlatBandPx,
                                  stats.at<int>(k, cv::CC_STAT_TOP) - kFlatBandPx,
                                  stats.at<int>(k, cv::CC_STAT_WIDTH) + 2 * kFlatBandPx,
                                  stats.at<int>(k, cv::CC_STAT_HEIGHT) + 2 * kFlatBandPx) &
                         cv::Rect(0, 0, W, H);
    const cv::Mat region = labels(box) == k;
    cv::Mat grown;
    cv::dilate(region, grown, disk);
    const cv::Mat band = grown & ~region & band_ok(box);
    std::vector<cv::Vec3d> P;  // (u, v, rho) of the band
    for (int y = 0; y < box.height; ++y) {
      const std::uint8_t* b = band.ptr<std::uint8_t>(y);
      const float* r = rho->ptr<float>(box.y + y) + box.x;
      for (int x = 0; x < box.width; ++x)
        if (b[x]) P.emplace_back(box.x + x, box.y + y, r[x]);
    }
    if (P.size() < 30) continue;
    auto on_plane = [](const cv::Vec3d& plane, const cv::Vec3d& q) {
      return std::abs(plane[0] * q[0] + plane[1] * q[1] + plane[2] - q[2]) <=
             kPlaneInlierRelative * q[2];
    };
    // RANSAC on at most 4000 band pixels (evenly strided), 300 minimal samples.
    const std::size_t stride = std::max<std::size_t>(1, P.size() / 4000);
    std::uniform_int_distribution<std::size_t> pick(0, P.size() - 1);
    cv::Vec3d best_plane;
    int best = -1;
    for (int it = 0; it < 300; ++it) {
      const cv::Vec3d a = P[pick(random)], b = P[pick(random)], c = P[pick(random)];
      const cv::Matx33d A(a[0], a[1], 1.0, b[0], b[1], 1.0, c[0], c[1], 1.0);
      cv::Vec3d plane;
      if (!cv::solve(A, cv::Vec3d(a[2], b[2], c[2]), plane, cv::DECOMP_LU)) continue;
      int in = 0;
      for (std::size_t i = 0; i < P.size(); i += stride) in += on_plane(plane, P[i]) ? 1 : 0;
      if (in > best) {
        best = in;
        best_plane = plane;
      }
    }
    if (best < 3) continue;
    // Least squares on every inlier of the best sample's plane, then the share on the refit.
    cv::Matx33d AtA = cv::Matx33d::zeros();
    cv::Vec3d Atb(0.0, 0.0, 0.0);
    for (const cv::Vec3d& q : P) {
      if (!on_plane(best_plane, q)) continue;
      const cv::Vec3d row(q[0], q[1], 1.0);
      AtA += row * row.t();
      Atb += q[2] * row;
    }
    cv::Vec3d plane;
    if (!cv::solve(AtA, Atb, plane, cv::DECOMP_CHOLESKY)) continue;
    const auto inliers =
        std::count_if(P.begin(), P.end(), [&](const cv::Vec3d& q) { return on_plane(plane, q); });
    if (static_cast<double>(inliers) < kPlaneMinInlierShare * static_cast<double>(P.size()))
      continue;
    for (int y = 0; y < box.height; ++y) {
      const std::uint8_t* in_region = region.ptr<std::uint8_t>(y);
      float* r = rho->ptr<float>(box.y + y) + box.x;
      float* c = conf->ptr<float>(box.y + y) + box.x;
      float* v = valid_f->ptr<float>(box.y + y) + box.x;
      for (int x = 0; x < box.width; ++x) {
        if (!in_region[x]) continue;
        const double value = plane[0] * (box.x + x) + plane[1] * (box.y + y) + plane[2];
        if (!(value >= 0.5 * rho_lo && value <= 2.0 * rho_hi)) continue;
        r[x] = static_cast<float>(value);
        c[x] = kPlaneFillConfidence;
        v[x] = 1.0f;
        ++filled;
      }
    }
  }
  return filled;
}

/// The pixels whose depth the views resolve to the given fraction (CV_8U, 255 = resolved): a
/// change of inverse depth by fraction * rho moves the point by at least kResolvablePixels in
/// some view. For a reference ray x~ = (x_n, y_n, 1) at inverse depth rho, view j sees
/// v = R x~ + rho t ((R, t) = reference -> view j), and the image motion per unit inverse depth
/// is d p_j / d rho = (fx (t_x - t_z v_x / v_z), fy (t_y - t_z v_y / v_z)) / v_z, which vanishes
/// at the epipoles. Pixels without depth (rho <= 0) are 0. Views are tried widest first.
cv::Mat ResolvedDepthMask(const PreparedScan& p, const std::vector<int>& views, const cv::Mat& rho,
                          double fraction) {
  const PinholeCamera& cam = p.camera;
  struct Motion {
    Eigen::Matrix3d R;
    Eigen::Vector3d t;
  };
  std::vector<Motion> motions;
  for (int j : views) {
    const Eigen::Isometry3d T = p.T_ref_frame[static_cast<std::size_t>(j)].inverse();
    motions.push_back({T.linear(), T.translation()});
  }
  const double need = kResolvablePixels * kResolvablePixels;
  cv::Mat out(rho.size(), CV_8U, cv::Scalar(0));
  cv::parallel_for_(cv::Range(0, rho.rows), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      const float* r = rho.ptr<float>(y);
      std::uint8_t* o = out.ptr<std::uint8_t>(y);
      const double yn = (y - cam.cy) / cam.fy;
      for (int x = 0; x < rho.cols; ++x) {
        if (!(r[x] > 0.0f)) continue;
        const Eigen::Vector3d ray((x - cam.cx) / cam.fx, yn, 1.0);
        const double step = fraction * r[x];  // the inverse-depth change to resolve
        for (const Motion& m : motions) {
          const Eigen::Vector3d v = m.R * ray + r[x] * m.t;
          if (!(v.z() > 1e-9)) continue;  // behind view j: it cannot resolve this point
          const double s = step / v.z();
          const double gx = cam.fx * (m.t.x() - m.t.z() * v.x() / v.z()) * s;
          const double gy = cam.fy * (m.t.y() - m.t.z() * v.y() / v.z()) * s;
          if (gx * gx + gy * gy >= need) {
            o[x] = 255;
            break;
          }
        }
      }
    }
  });
  return out;
}

/// A copy of the prepared scan with frame `j` as the reference (for the left-right check).
PreparedScan ReReferenced(const PreparedScan& p, int j) {
  PreparedScan q = p;
  q.reference = j;
  const Eigen::Isometry3d T_j_ref = p.T_ref_frame[static_cast<std::size_t>(j)].inverse();
  for (std::size_t i = 0; i < p.T_ref_frame.size(); ++i) {
    q.T_ref_frame[i] = T_j_ref * p.T_ref_frame[i];
    q.baseline_m[i] = q.T_ref_frame[i].translation().norm();
  }
  return q;
}

/// Marks pixels whose inverse depth is not confirmed by the other view's map (projected there
/// and back). Returns the mask of consistent pixels.
cv::Mat LeftRightConsistent(const PreparedScan& p, int j, const PinholeCamera& cam,
                            const cv::Mat& rho_ref, const cv::Mat& rho_j, double max_diff) {
  const Eigen::Matrix3d K = cam.KEigen(), K_inv = K.inverse();
  const Eigen::Isometry3d T_ref_j = p.T_ref_frame[static_cast<std::size_t>(j)];
  const Eigen::Isometry3d T_j_ref = T_ref_j.inverse();
  cv::Mat ok(rho_ref.size(), CV_8U, cv::Scalar(0));
  for (int y = 0; y < rho_ref.rows; ++y)
    for (int x = 0; x < rho_ref.cols; ++x) {
      const double r = rho_ref.at<float>(y, x);
      if (!(r > 0.0)) continue;
      const Eigen::Vector3d X = T_j_ref * (K_inv * Eigen::Vector3d(x, y, 1.0) / r);
      if (X.z() <= 0.0) continue;
      const Eigen::Vector3d q = K * X;
      const int u = static_cast<int>(std::lround(q.x() / q.z()));
      const int v = static_cast<int>(std::lround(q.y() / q.z()));
      if (u < 0 || v < 0 || u >= rho_j.cols || v >= rho_j.rows) continue;
      const double rj = rho_j.at<float>(v, u);
      if (!(rj > 0.0)) continue;
      const Eigen::Vector3d Y = T_ref_j * (K_inv * Eigen::Vector3d(u, v, 1.0) / rj);
      if (Y.z() > 0.0 && std::abs(1.0 / Y.z() - r) <= max_diff) ok.at<std::uint8_t>(y, x) = 255;
    }
  return ok;
}

/// Fills invalid pixels (mask == 0) from the farther (smaller inverse depth) of the nearest valid
/// pixels on either side along rows (or columns when the epipolar motion is mostly vertical):
/// occluded pixels belong to the background. Only runs of at most max_run pixels are filled.
void FillFromBackground(cv::Mat* rho, const cv::Mat& valid, bool along_rows, int max_run) {
  cv::Mat r = along_rows ? *rho : rho->t();
  cv::Mat m = along_rows ? valid : valid.t();
  for (int y = 0; y < r.rows; ++y) {
    float* row = r.ptr<float>(y);
    const std::uint8_t* ok = m.ptr<std::uint8_t>(y);
    int x = 0;
    while (x < r.cols) {
      if (ok[x]) {
        ++x;
        continue;
      }
      const int start = x;
      while (x < r.cols && !ok[x]) ++x;
      const int end = x;  // [start, end) invalid
      if (end - start > max_run) continue;
      const float left = start > 0 ? row[start - 1] : std::numeric_limits<float>::quiet_NaN();
      const float right = end < r.cols ? row[end] : std::numeric_limits<float>::quiet_NaN();
      float fill = std::isnan(left) ? right : std::isnan(right) ? left : std::min(left, right);
      for (int i = start; i < end; ++i) row[i] = fill;
    }
  }
  *rho = along_rows ? r : r.t();
}

}  // namespace

void ReconstructFast(const PreparedScan& p, const DepthOptions& o, DepthResult* out) {
  StageTimer timer(&out->timings);
  double lo = 0.0, hi = 0.0;
  ResolveDepthRange(p, o, &lo, &hi);
  out->min_depth_m = lo;
  out->max_depth_m = hi;
  std::vector<int> views =
      SelectViews(p, std::min(o.max_views == 0 ? kMaxViews : o.max_views, kMaxViews));
  const Plan plan = MakePlan(p, views, lo, hi, o);
  timer.Mark("range");
  const bool two_view = views.size() == 1;
  std::vector<int> frames = views;
  frames.push_back(p.reference);
  const std::vector<Level> levels = BuildPyramid(p, frames, plan.level);
  timer.Mark("pyramid");

  cv::Mat rho, conf;
  CoarseSweep(p, levels[static_cast<std::size_t>(plan.level)], views, plan, o, &rho, &conf, &timer);
  const Level& coarse = levels[static_cast<std::size_t>(plan.level)];
  cv::Mat valid = conf >= static_cast<float>(o.min_confidence);
  // Speckles: small regions whose plane index differs from their surroundings.
  {
    cv::Mat index16;
    cv::Mat idx = (rho - plan.rho_min) / plan.step * 16.0;
    idx.convertTo(index16, CV_16S);
    index16.setTo(-16, ~valid);
    const double s = std::pow(0.5, plan.level);
    cv::filterSpeckles(index16, -16, std::max(4, static_cast<int>(200 * s * s)), 16);
    valid &= index16 >= 0;
  }
  if (two_view) {
    const int j = views[0];
    const PreparedScan q = ReReferenced(p, j);
    std::vector<int> back = {p.reference};
    std::vector<int> qframes = {p.reference, j};
    const std::vector<Level> qlevels = BuildPyramid(q, qframes, plan.level);
    cv::Mat rho_j, conf_j;
    CoarseSweep(q, qlevels[static_cast<std::size_t>(plan.level)], back, plan, o, &rho_j, &conf_j,
                nullptr);
    valid &= LeftRightConsistent(p, j, coarse.camera, rho, rho_j, o.lr_max_diff_planes * plan.step);
    timer.Mark("left_right");
  }
  // Background fill of occlusions (two views) and of small holes.
  {
    const Eigen::Vector3d t = p.T_ref_frame[static_cast<std::size_t>(views[0])].translation();
    const bool rows = std::abs(t.x()) >= std::abs(t.y());
    const double s = std::pow(0.5, plan.level);
    const int max_run = two_view ? coarse.camera.width / 2
                                 : std::max(2, static_cast<int>(std::sqrt(o.max_hole_area_px) * s));
    cv::Mat filled = rho.clone();
    filled.setTo(std::numeric_limits<float>::quiet_NaN(), ~valid);
    if (o.max_hole_area_px > 0 || two_view) FillFromBackground(&filled, valid, rows, max_run);
    cv::Mat now_valid = filled == filled;  // not NaN
    conf.setTo(0.0f, ~valid);
    conf.setTo(0.3f, now_valid & ~valid);  // filled: a guess from the background, flagged as such
    valid = now_valid;
    filled.setTo(static_cast<float>(plan.rho_min), ~valid);
    rho = filled;
  }
  timer.Mark("filter");
  const int best_k = std::max(
      1, static_cast<int>(std::ceil(o.best_view_fraction * static_cast<double>(views.size()))));
  double step = plan.step;
  cv::Mat valid_f;
  valid.convertTo(valid_f, CV_32F, 1.0 / 255.0);
  // Census band refinement down to level 1; level 0 is refined on intensities only.
  for (int l = plan.level - 1; l >= 1; --l) {
    step *= 0.5;
    const Level& level = levels[static_cast<std::size_t>(l)];
    RefineLevel(p, level, views, step, best_k, &rho, &conf);
    cv::resize(valid_f, valid_f, cv::Size(level.camera.width, level.camera.height), 0, 0,
               cv::INTER_NEAREST);
  }
  if (plan.level > 0) {
    step *= 0.5;
    const cv::Size full = p.camera.size();
    cv::resize(rho, rho, full, 0, 0, cv::INTER_NEAREST);
    cv::resize(conf, conf, full, 0, 0, cv::INTER_LINEAR);
    cv::resize(valid_f, valid_f, full, 0, 0, cv::INTER_NEAREST);
    timer.Mark("refine");
  }
  cv::medianBlur(rho, rho, 3);
  const SubpixelInputs sub = MakeSubpixelInputs(p, views);
  timer.Mark("normalise");
  // After a coarse start the estimate may be a whole step off; after a full-resolution SGM
  // only the sub-step remains.
  const double h = plan.level > 0 ? step : 0.5 * step;
  {
    const Eigen::Vector3d t = p.T_ref_frame[static_cast<std::size_t>(views[0])].translation();
    // Seeing past an occluder needs views on its far side among the best k: with fewer than
    // three (scans of under five matched views) the competition is decided by the wrong views.
    if (best_k >= 3)
      ResolveEdges(sub, h, best_k, std::abs(t.x()) >= std::abs(t.y()), kEdgeRadiusPx, &rho);
  }
  timer.Mark("edges");
  SubpixelRefine(sub, h, best_k, &rho);
  SubpixelRefine(sub, 0.5 * h, best_k, &rho);
  timer.Mark("subpixel");
  if (o.fill_flat_planes) {
    FillFlatRegionsFromPlanes(p.gray[static_cast<std::size_t>(p.reference)], plan.rho_min,
                              plan.rho_max, &rho, &conf, &valid_f);
    timer.Mark("planes");
  }
  cv::Mat ok = (valid_f > 0.5f) & (conf >= static_cast<float>(std::min(o.min_confidence, 0.3))) &
               (rho > 0.0f);
  if (o.depth_resolution_fraction > 0.0) {
    // A depth change by the fraction f is a change of inverse depth by about f rho.
    ok &= ResolvedDepthMask(p, views, rho, o.depth_resolution_fraction);
    timer.Mark("resolution");
  }
  out->depth_m = cv::Mat(rho.size(), CV_32F, std::numeric_limits<float>::quiet_NaN());
  cv::Mat depth = 1.0 / rho;
  depth.copyTo(out->depth_m, ok);
  out->confidence = cv::Mat::zeros(rho.size(), CV_32F);
  conf.copyTo(out->confidence, ok);
  timer.Mark("finish");
}

}  // namespace armeye::depth_internal
