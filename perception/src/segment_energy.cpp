#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "segment_internal.hpp"

namespace armeye {
namespace segment_detail {
namespace {

// Floors on the diagonal of S_rho (units of each rho component squared): an appearance step of 1
// (8-bit units), a texture step of 0.01, 1 mm of depth and a curvature of 0.005, so a cue that is
// constant inside the seeds does not make S_rho singular.
constexpr double kRhoFloor[4] = {1.0, 1e-4, 1e-6, 2.5e-5};

float AppearanceDiff(const std::uint8_t* a, const std::uint8_t* b, int channels, bool hsv) {
  float s = 0;
  for (int c = 0; c < channels; ++c) {
    float d = std::abs(static_cast<float>(a[c]) - static_cast<float>(b[c]));
    if (hsv && c == 0) d = std::min(d, 256.0f - d);  // hue is circular
    s += d * d;
  }
  return std::sqrt(s);
}

}  // namespace

ObjectProblem BuildObjectProblem(const SceneFeatures& f, const SeedResult& seeds, int seed_id,
                                 const SegmentParams& params) {
  const cv::Size size = seeds.seeds.size();
  ObjectProblem p;
  p.seed_id = seed_id;
  const cv::Mat seed_mask = seeds.seeds == seed_id;
  const cv::Rect seed_box = cv::boundingRect(seed_mask);
  const int grow = static_cast<int>(std::ceil(params.band_px)) + 2;
  p.roi = cv::Rect(seed_box.x - grow, seed_box.y - grow, seed_box.width + 2 * grow,
                   seed_box.height + 2 * grow) &
          cv::Rect(0, 0, size.width, size.height);
  const cv::Rect roi = p.roi;
  // Hard constraints: this seed = object; background seed and other seeds = background; pixels
  // farther than the band from this seed cannot be this object either.
  cv::Mat dist;
  cv::distanceTransform(seed_mask(roi) == 0, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  p.hard = cv::Mat(roi.size(), CV_8U, cv::Scalar(0));
  for (int y = 0; y < roi.height; ++y) {
    const std::uint16_t* s = seeds.seeds.ptr<std::uint16_t>(y + roi.y) + roi.x;
    const float* d = dist.ptr<float>(y);
    std::uint8_t* h = p.hard.ptr<std::uint8_t>(y);
    for (int x = 0; x < roi.width; ++x) {
      if (s[x] == seed_id) {
        h[x] = 1;
      } else if (s[x] != 0 || d[x] > params.band_px) {
        h[x] = 2;
      }
    }
  }
  // Region models from the seeds (3.4): object = this seed, background = background seed and
  // other objects' seeds inside the window around the roi.
  const int bw = params.background_window_px > 0 ? params.background_window_px
                                                 : std::max(size.width, size.height);
  const cv::Rect win = cv::Rect(roi.x - bw, roi.y - bw, roi.width + 2 * bw, roi.height + 2 * bw) &
                       cv::Rect(0, 0, size.width, size.height);
  const int ch = f.appearance.channels();
  const bool hsv = params.features.color == ColorSpace::kHsv && ch == 3;
  const int bins = ch == 3 ? params.histogram_bins : 4 * params.histogram_bins;
  AppearanceHistogram h_obj(ch, bins, params.histogram_prior);
  AppearanceHistogram h_bg(ch, bins, params.histogram_prior);
  const int td = f.texture.channels();
  std::vector<cv::Point> obj_px, bg_px;
  for (int y = win.y; y < win.y + win.height; ++y) {
    const std::uint16_t* s = seeds.seeds.ptr<std::uint16_t>(y);
    const std::uint8_t* a = f.appearance.ptr<std::uint8_t>(y);
    for (int x = win.x; x < win.x + win.width; ++x) {
      if (s[x] == seed_id) {
        h_obj.Add(a + x * ch);
        obj_px.emplace_back(x, y);
      } else if (s[x] != 0) {
        h_bg.Add(a + x * ch);
        bg_px.emplace_back(x, y);
      }
    }
  }
  h_obj.Finish();
  h_bg.Finish();
  auto gather = [&](const std::vector<cv::Point>& px, std::vector<float>* tex,
                    std::vector<float>* curv) {
    const std::size_t stride =
        std::max<std::size_t>(1, px.size() / static_cast<std::size_t>(params.gmm_max_samples));
    for (std::size_t i = 0; i < px.size(); i += stride) {
      const float* t = f.texture.ptr<float>(px[i].y) + px[i].x * td;
      tex->insert(tex->end(), t, t + td);
      if (f.curvature_valid.at<std::uint8_t>(px[i])) curv->push_back(f.curvature.at<float>(px[i]));
    }
  };
  std::vector<float> tex_o, tex_b, cur_o, cur_b;
  gather(obj_px, &tex_o, &cur_o);
  gather(bg_px, &tex_b, &cur_b);
  Gmm g_tex_o, g_tex_b, g_cur_o, g_cur_b;
  const auto s0 = static_cast<std::uint32_t>(seed_id * 7919);
  g_tex_o.Fit(tex_o, td, params.texture_components, params.gmm_iterations, s0 + 1);
  g_tex_b.Fit(tex_b, td, params.texture_components, params.gmm_iterations, s0 + 2);
  g_cur_o.Fit(cur_o, 1, params.curvature_components, params.gmm_iterations, s0 + 3);
  g_cur_b.Fit(cur_b, 1, params.curvature_components, params.gmm_iterations, s0 + 4);
  // Unary (eq. 3.23): sum of -ln P over the features; depth is not a region cue (3.4.3).
  p.cost_object = cv::Mat(roi.size(), CV_32F);
  p.cost_background = cv::Mat(roi.size(), CV_32F);
  for (int y = 0; y < roi.height; ++y) {
    const std::uint8_t* a = f.appearance.ptr<std::uint8_t>(y + roi.y);
    const float* t = f.texture.ptr<float>(y + roi.y);
    const float* k = f.curvature.ptr<float>(y + roi.y);
    const std::uint8_t* kv = f.curvature_valid.ptr<std::uint8_t>(y + roi.y);
    float* co = p.cost_object.ptr<float>(y);
    float* cb = p.cost_background.ptr<float>(y);
    for (int x = 0; x < roi.width; ++x) {
      const int X = x + roi.x;
      float o = h_obj.NegLog(a + X * ch) + g_tex_o.NegLogLikelihood(t + X * td);
      float b = h_bg.NegLog(a + X * ch) + g_tex_b.NegLogLikelihood(t + X * td);
      if (kv[X] && !cur_o.empty() && !cur_b.empty()) {
        o += g_cur_o.NegLogLikelihood(k + X);
        b += g_cur_b.NegLogLikelihood(k + X);
      }
      co[x] = o;
      cb[x] = b;
    }
  }
  // Pairwise feature differences rho_ij (eq. 3.31) for directions 4..7.
  const int off = params.texture_offset_px;
  const bool use_dz = params.pairwise_depth, use_kn = params.pairwise_curvature;
  cv::Mat rho(roi.height, roi.width * 4, CV_32FC4, cv::Scalar::all(0));
  cv::Matx44d S = cv::Matx44d::zeros();
  double n_pairs = 0;
  for (int y = 0; y < roi.height; ++y) {
    const int Y = y + roi.y;
    for (int x = 0; x < roi.width; ++x) {
      const int X = x + roi.x;
      for (int c = 0; c < 4; ++c) {
        const int k = 4 + c;
        const int nx = x + kGridDx[k], ny = y + kGridDy[k];
        if (nx < 0 || ny < 0 || nx >= roi.width || ny >= roi.height) continue;
        const int NX = nx + roi.x, NY = ny + roi.y;
        const float da = AppearanceDiff(f.appearance.ptr<std::uint8_t>(Y) + X * ch,
                                        f.appearance.ptr<std::uint8_t>(NY) + NX * ch, ch, hsv);
        // Texture from patches on opposite sides of the edge.
        const int ax = std::clamp(X - off * kGridDx[k], 0, size.width - 1);
        const int ay = std::clamp(Y - off * kGridDy[k], 0, size.height - 1);
        const int bx = std::clamp(NX + off * kGridDx[k], 0, size.width - 1);
        const int by = std::clamp(NY + off * kGridDy[k], 0, size.height - 1);
        const float* ta = f.texture.ptr<float>(ay) + ax * td;
        const float* tb = f.texture.ptr<float>(by) + bx * td;
        float dt = 0;
        for (int d = 0; d < td; ++d) dt += (ta[d] - tb[d]) * (ta[d] - tb[d]);
        dt = std::sqrt(dt);
        const float z0 = f.depth_m.at<float>(Y, X), z1 = f.depth_m.at<float>(NY, NX);
        const float dz = (IsValidDepth(z0) && IsValidDepth(z1)) ? std::abs(z0 - z1) : 0.0f;
        const float k0 = f.curvature.at<float>(Y, X), k1 = f.curvature.at<float>(NY, NX);
        const float kn = std::max(std::max(-k0, 0.0f), std::max(-k1, 0.0f));  // eq. 3.32
        // Components switched off by the parameters are 0: S_rho keeps only its floor there and
        // they add nothing to the distance.
        const cv::Vec4f r(da, dt, use_dz ? dz : 0.0f, use_kn ? kn : 0.0f);
        rho.at<cv::Vec4f>(y, x * 4 + c) = r;
        const std::uint8_t h0 = p.hard.at<std::uint8_t>(y, x), h1 = p.hard.at<std::uint8_t>(ny, nx);
        const std::uint16_t s0v = seeds.seeds.at<std::uint16_t>(Y, X);
        const std::uint16_t s1v = seeds.seeds.at<std::uint16_t>(NY, NX);
        const bool same_region =
            (h0 == 1 && h1 == 1) || (s0v == kBackgroundSeed && s1v == kBackgroundSeed);
        if (same_region) {  // eq. 3.33
          const cv::Vec4d rd(r[0], r[1], r[2], r[3]);
          S += rd * rd.t();
          n_pairs += 1;
        }
      }
    }
  }
  if (n_pairs > 0) S *= 1.0 / n_pairs;
  for (int a = 0; a < 4; ++a) S(a, a) = std::max(S(a, a), kRhoFloor[a]);
  p.S_rho = S;
  const cv::Matx44d Si = S.inv(cv::DECOMP_CHOLESKY);
  p.distance = cv::Mat(roi.size(), CV_32FC4, cv::Scalar::all(0));
  for (int y = 0; y < roi.height; ++y) {
    for (int x = 0; x < roi.width; ++x) {
      cv::Vec4f& out = p.distance.at<cv::Vec4f>(y, x);
      for (int c = 0; c < 4; ++c) {
        const cv::Vec4f r = rho.at<cv::Vec4f>(y, x * 4 + c);
        const cv::Vec4d rd(r[0], r[1], r[2], r[3]);
        out[c] = static_cast<float>((rd.t() * Si * rd)(0));
      }
    }
  }
  return p;
}

}  // namespace segment_detail

GridGraph8<float> ObjectProblem::BuildGraph(double T, double nu) const {
  if (!(T > 0) || !(nu > 0)) throw std::invalid_argument("segment energy: T and nu must be > 0");
  const int w = roi.width, h = roi.height;
  GridGraph8<float> g(w, h);
  const float inv_nu = static_cast<float>(1.0 / nu), inv_t = static_cast<float>(1.0 / T);
  for (int y = 0; y < h; ++y) {
    const cv::Vec4f* d = distance.ptr<cv::Vec4f>(y);
    for (int x = 0; x < w; ++x) {
      const int i = y * w + x;
      for (int c = 0; c < 4; ++c) {
        const int k = 4 + c;
        const int nx = x + kGridDx[k], ny = y + kGridDy[k];
        if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
        const float wgt =
            std::exp(-d[x][c] * inv_nu) / segment_detail::kEdgeLengthPx[c] * inv_t;  // eq. 3.30
        g.AddSymmetric(i, k, wgt);
      }
    }
  }
  segment_detail::SetTerminalLinks(hard, cost_object, cost_background, &g);
  return g;
}

double segment_detail::SetTerminalLinks(const cv::Mat& hard, const cv::Mat& cost_object,
                                        const cv::Mat& cost_background, GridGraph8<float>* graph) {
  GridGraph8<float>& g = *graph;
  const int w = g.width, h = g.height;
  float kmax = 0;
  for (int i = 0; i < w * h; ++i) {
    float s = 0;
    for (int k = 0; k < 8; ++k) s += g.arc_cap[static_cast<std::size_t>(i) * 8 + k];
    kmax = std::max(kmax, s);
  }
  const float K = 1.0f + kmax;
  double common = 0;
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* hd = hard.ptr<std::uint8_t>(y);
    const float* co = cost_object.ptr<float>(y);
    const float* cb = cost_background.ptr<float>(y);
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y * w + x);
      if (hd[x] == 1) {
        g.source_cap[i] = K;
      } else if (hd[x] == 2) {
        g.sink_cap[i] = K;
      } else {
        const float m = std::min(co[x], cb[x]);
        g.source_cap[i] = cb[x] - m;  // paid when the pixel ends on the background side
        g.sink_cap[i] = co[x] - m;    // paid when it ends on the object side
        common += m;
      }
    }
  }
  return common;
}

double ObjectProblem::Energy(const cv::Mat& object_mask, double T, double nu) const {
  if (object_mask.size() != roi.size() || object_mask.type() != CV_8U) {
    throw std::invalid_argument("segment energy: mask must be CV_8U of the roi size");
  }
  double e_unary = 0, e_pair = 0;
  const int w = roi.width, h = roi.height;
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* m = object_mask.ptr<std::uint8_t>(y);
    const std::uint8_t* hd = hard.ptr<std::uint8_t>(y);
    const cv::Vec4f* d = distance.ptr<cv::Vec4f>(y);
    for (int x = 0; x < w; ++x) {
      if (hd[x] == 0) {
        e_unary += m[x] ? cost_object.at<float>(y, x) : cost_background.at<float>(y, x);
      }
      for (int c = 0; c < 4; ++c) {
        const int k = 4 + c;
        const int nx = x + kGridDx[k], ny = y + kGridDy[k];
        if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
        if ((m[x] != 0) != (object_mask.at<std::uint8_t>(ny, nx) != 0)) {
          e_pair += std::exp(-d[x][c] / nu) / segment_detail::kEdgeLengthPx[c];
        }
      }
    }
  }
  return e_unary + e_pair / T;
}

cv::Mat CutObject(const ObjectProblem& problem, double T, double nu, GridMaxFlow<float>* solver) {
  GridMaxFlow<float> local;
  GridMaxFlow<float>& s = solver ? *solver : local;
  s.Solve(problem.BuildGraph(T, nu));
  cv::Mat mask(problem.roi.size(), CV_8U);
  const auto& side = s.SourceSide();
  for (int y = 0; y < mask.rows; ++y) {
    std::uint8_t* m = mask.ptr<std::uint8_t>(y);
    for (int x = 0; x < mask.cols; ++x)
      m[x] = side[static_cast<std::size_t>(y * mask.cols + x)] ? 255 : 0;
  }
  return mask;
}

}  // namespace armeye
