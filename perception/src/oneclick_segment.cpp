#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "armeye/perception/segment_oneclick.hpp"
#include "oneclick_internal.hpp"
#include "oneclick_models.hpp"
#include "param_table.hpp"
#include "segment_internal.hpp"

namespace armeye {
namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

SegmentParams FeatureParams(const OneClickOptions& o) {
  SegmentParams p = o.ch3;
  p.features = o.features;
  p.texture_dims = o.texture_dims;
  p.depth_median_ksize = o.depth_median_ksize;
  return p;
}

// Median of the valid depth in the 5x5 window of (u, v); NaN when there is none.
float SeedDepth(const cv::Mat& depth_m, int u, int v) {
  std::vector<float> z;
  for (int y = v - 2; y <= v + 2; ++y) {
    for (int x = u - 2; x <= u + 2; ++x) {
      if (x < 0 || y < 0 || x >= depth_m.cols || y >= depth_m.rows) continue;
      const float d = depth_m.at<float>(y, x);
      if (IsValidDepth(d)) z.push_back(d);
    }
  }
  if (z.empty()) return std::numeric_limits<float>::quiet_NaN();
  std::nth_element(z.begin(), z.begin() + static_cast<std::ptrdiff_t>(z.size() / 2), z.end());
  return z[z.size() / 2];
}

// The work window and its seeds (4.1) with the features; `texture` = also the texture bank,
// `sphere_only` = curvature only inside the outer sphere (chapter 4 uses nothing beyond it).
oneclick_detail::Window MakeWindow(const SegmentInput& in, int u, int v, const OneClickOptions& o,
                                   double object_seed_radius_m, bool texture, bool sphere_only,
                                   std::vector<std::pair<std::string, double>>* t) {
  using oneclick_detail::Window;
  const SegmentParams fp = FeatureParams(o);
  std::string error;
  if (!in.camera.IsValid(&error)) throw std::invalid_argument("segment: camera: " + error);
  const cv::Size size = in.camera.size();
  if (in.depth_m.size() != size || in.depth_m.type() != CV_32F) {
    throw std::invalid_argument("segment: depth must be CV_32F metres of the camera size");
  }
  if (!in.confidence.empty() && (in.confidence.size() != size || in.confidence.type() != CV_32F)) {
    throw std::invalid_argument(
        "segment: confidence must be empty or CV_32F (0..1) of the camera size");
  }
  if (u < 0 || v < 0 || u >= size.width || v >= size.height) {
    throw std::invalid_argument("segment: seed (" + std::to_string(u) + ", " + std::to_string(v) +
                                ") is outside the " + std::to_string(size.width) + "x" +
                                std::to_string(size.height) + " image");
  }
  float z = SeedDepth(in.depth_m, u, v);
  Window w;
  w.clicked_px = cv::Point(u, v);
  if (!IsValidDepth(z)) {
    // A hole in the depth under the click: the nearest pixel with depth, within seed_search_px
    // (it becomes the seed; the result reports it).
    double best = std::numeric_limits<double>::infinity();
    const int rs = o.seed_search_px;
    for (int y = std::max(0, v - rs); y <= std::min(size.height - 1, v + rs); ++y) {
      const float* d = in.depth_m.ptr<float>(y);
      for (int x = std::max(0, u - rs); x <= std::min(size.width - 1, u + rs); ++x) {
        const double r2 =
            static_cast<double>(x - u) * (x - u) + static_cast<double>(y - v) * (y - v);
        if (IsValidDepth(d[x]) && r2 <= static_cast<double>(rs) * rs && r2 < best) {
          best = r2;
          w.depth_px = cv::Point(x, y);
        }
      }
    }
    if (std::isfinite(best)) {
      u = w.depth_px.x;
      v = w.depth_px.y;
      z = SeedDepth(in.depth_m, u, v);
    }
  }
  if (!IsValidDepth(z)) {
    throw std::invalid_argument("segment: seed (" + std::to_string(w.clicked_px.x) + ", " +
                                std::to_string(w.clicked_px.y) + ") has no valid depth within " +
                                std::to_string(std::max(2, o.seed_search_px)) + " px");
  }
  w.depth_px = cv::Point(u, v);
  const Eigen::Vector3d seed_camera = in.camera.Unproject(Eigen::Vector2d(u, v), z);
  // The window: the image of the outer sphere, shrunk to the pixels whose points lie inside it
  // (everything else is background anyway), plus a margin.
  {
    const double r_px =
        std::max(in.camera.fx, in.camera.fy) * o.background_outer_m / z + o.crop_margin_px;
    const int r = static_cast<int>(std::ceil(r_px));
    const cv::Rect square =
        cv::Rect(u - r, v - r, 2 * r + 1, 2 * r + 1) & cv::Rect(0, 0, size.width, size.height);
    PinholeCamera sc = in.camera;
    sc.width = square.width;
    sc.height = square.height;
    sc.cx -= square.x;
    sc.cy -= square.y;
    const cv::Mat pts = DepthToPointsCamera(in.depth_m(square).clone(), sc);
    cv::Mat inside(square.size(), CV_8U, cv::Scalar(0));
    for (int y = 0; y < square.height; ++y) {
      for (int x = 0; x < square.width; ++x) {
        const cv::Vec3f p = pts.at<cv::Vec3f>(y, x);
        if (std::isfinite(p[2]) &&
            (Eigen::Vector3d(p[0], p[1], p[2]) - seed_camera).norm() <= o.background_outer_m) {
          inside.at<std::uint8_t>(y, x) = 255;
        }
      }
    }
    cv::Rect b = cv::boundingRect(inside) + square.tl();
    const int m = static_cast<int>(std::ceil(o.crop_margin_px));
    b = cv::Rect(b.x - m, b.y - m, b.width + 2 * m, b.height + 2 * m) | cv::Rect(u, v, 1, 1);
    w.rect = b & cv::Rect(0, 0, size.width, size.height);
  }
  w.image_size = size;
  w.input.image = in.image(w.rect);
  w.input.depth_m = in.depth_m(w.rect);
  if (!in.confidence.empty()) w.input.confidence = in.confidence(w.rect);
  w.input.camera = in.camera;
  w.input.camera.width = w.rect.width;
  w.input.camera.height = w.rect.height;
  w.input.camera.cx -= w.rect.x;
  w.input.camera.cy -= w.rect.y;
  w.input.T_base_camera = in.T_base_camera;
  w.seed_px = cv::Point(u - w.rect.x, v - w.rect.y);
  w.seed_camera_m = seed_camera;
  const cv::Size ws = w.rect.size();
  w.object_seed = cv::Mat(ws, CV_8U, cv::Scalar(0));
  w.background_seed = cv::Mat(ws, CV_8U, cv::Scalar(0));
  w.outside = cv::Mat(ws, CV_8U, cv::Scalar(0));
  const cv::Mat raw = DepthToPointsCamera(w.input.depth_m, w.input.camera);
  for (int y = 0; y < ws.height; ++y) {
    for (int x = 0; x < ws.width; ++x) {
      const cv::Vec3f p = raw.at<cv::Vec3f>(y, x);
      if (!std::isfinite(p[2])) continue;
      const double d = (Eigen::Vector3d(p[0], p[1], p[2]) - w.seed_camera_m).norm();
      if (d <= object_seed_radius_m) {
        w.object_seed.at<std::uint8_t>(y, x) = 255;
      } else if (d > o.background_outer_m) {
        w.outside.at<std::uint8_t>(y, x) = 255;
      } else if (d >= o.background_inner_m) {
        w.background_seed.at<std::uint8_t>(y, x) = 255;
      }
    }
  }
  // The object seed is the part connected to the seed pixel (or its nearest seed pixel).
  cv::Mat anchor(ws, CV_8U, cv::Scalar(0));
  cv::circle(anchor, w.seed_px, 2, cv::Scalar(255), -1);
  cv::Mat kept = oneclick_detail::KeepAnchoredComponents(w.object_seed, anchor);
  if (cv::countNonZero(kept) > 0) w.object_seed = kept;
  if (cv::countNonZero(w.object_seed) == 0) {
    throw std::invalid_argument("segment: seed (" + std::to_string(u) + ", " + std::to_string(v) +
                                "): no points within the object seed radius");
  }
  segment_detail::ComputeBaseFeatures(w.input, fp, &w.features, t,
                                      sphere_only ? cv::Mat(w.outside == 0) : cv::Mat());
  w.points_camera = DepthToPointsCamera(w.features.depth_smoothed_m, w.input.camera);
  if (texture) {
    // 4000 samples pin the 72-dimensional covariance of the principal components down.
    segment_detail::ComputeTextureFeature(w.input.image, fp, {}, &w.features, t,
                                          o.texture_downsample, 4000);
  }
  return w;
}

// ---- chapter 4 ----

struct Ch4Scene {
  const oneclick_detail::Window* w = nullptr;
  cv::Mat normals;  // Hough normals, camera frame
  cv::Mat lab;      // appearance as float channels
  int ach = 1;
  int td = 3;
  int texture_offset_px = 3;
  // The part of the window the cut can change: the bounding box of the pixels that are not hard
  // background (inside the inner sphere) grown by one pixel, so every n-link of a free pixel is
  // inside it. Outside it everything is hard background: cutting only this box gives the same
  // labels as cutting the whole window.
  cv::Rect active;
  // Per pixel i of `active` and direction 4 + c: raw rho (eq. 4.10) and junction type of the
  // edge, computed once (they do not depend on the regions); type 255 = both ends hard
  // background (never cut).
  std::vector<cv::Vec4f> edge_rho;
  std::vector<std::uint8_t> edge_type;
  // Ranges of the texture and curvature KDEs over the window (shared by both models).
  float t_lo[3] = {0, 0, 0}, t_hi[3] = {1, 1, 1};
  float k_lo = -1, k_hi = 1;
  // Per window pixel: its bin in the appearance, texture and curvature KDE grids (fixed ranges,
  // so computed once); curvature -1 where unknown.
  int kde_bins = 32;
  std::vector<std::int32_t> bin_a, bin_t, bin_k;
  oneclick_detail::Plane support;  // the supporting plane (valid = false: none), camera frame
};

// The supporting plane's band for a seed point `seed_h_m` above it: support_inlier_m, or with
// support_min_band_m > 0 and support_seed_clip_share > 0 (a flat object: a card 2 mm high lies
// inside the 4 mm band) the smaller min(support_inlier_m, support_seed_clip_share x seed_h_m),
// the height below which the object seed is clipped too.
bool PerClickBand(const OneClickOptions& o) {
  return o.support_min_band_m > 0 && o.support_seed_clip_share > 0;
}
double SupportBand(double seed_h_m, const OneClickOptions& o) {
  if (!PerClickBand(o)) return o.support_inlier_m;
  return std::min(o.support_inlier_m, o.support_seed_clip_share * std::abs(seed_h_m));
}

// A plane may be the support only if the seed lies above its band (the clicked face is never the
// support): more than support_inlier_m above it, or with the per-click band (SupportBand) high
// enough for a band of at least support_min_band_m.
bool SeedHeightAccepted(double seed_h_m, const OneClickOptions& o) {
  if (!PerClickBand(o)) return seed_h_m > o.support_inlier_m;
  return SupportBand(seed_h_m, o) >= o.support_min_band_m && seed_h_m > SupportBand(seed_h_m, o);
}

// The supporting plane (beyond the thesis; the dominant-plane label of Bjorkman and Kragic 2010):
// CV_8U window mask (255) of the points within the click's band (SupportBand: support_inlier_m,
// or less under a flat object) of the plane or below it, inside the outer sphere and outside the
// object seed (*band_out, may be null, gets the band); empty when support_inlier_m = 0 or no plane
// was accepted. The plane: RANSAC (locally optimised with support_lo_ransac) on the smoothed points
// inside the outer sphere outside the object seed; accepted only if its normal is within
// support_max_tilt_deg of the base frame's +z, the seed point lies above its band
// (SeedHeightAccepted: the clicked face is never the support) and at least support_min_ring_share
// of the background ring's points lie within support_fit_m of it. When none passes and
// support_near_min_share > 0: the plane holding that share of the points inside the inner sphere
// (same tilt and seed tests), and the mask is only its band (on either side). *plane_out (may be
// null) gets it, oriented with the seed on the positive side.
cv::Mat SupportMask(const oneclick_detail::Window& w, const OneClickOptions& o,
                    oneclick_detail::Plane* plane_out, double* band_out) {
  if (!(o.support_inlier_m > 0)) return cv::Mat();
  const cv::Size ws = w.rect.size();
  // Candidates: the smoothed points inside the outer sphere outside the object seed; the ring's
  // points (the background known by the initialisation, thesis 4.1) apart, for the acceptance.
  std::vector<Eigen::Vector3d> pts, ring_pts, near_pts;
  std::size_t candidates = 0;
  for (int y = 0; y < ws.height; ++y) {
    for (int x = 0; x < ws.width; ++x) {
      candidates += !w.outside.at<std::uint8_t>(y, x) && !w.object_seed.at<std::uint8_t>(y, x);
    }
  }
  const std::size_t stride = std::max<std::size_t>(1, candidates / 6000);
  std::size_t k = 0;
  for (int y = 0; y < ws.height; ++y) {
    const cv::Vec3f* p = w.points_camera.ptr<cv::Vec3f>(y);
    for (int x = 0; x < ws.width; ++x) {
      if (w.outside.at<std::uint8_t>(y, x) || w.object_seed.at<std::uint8_t>(y, x)) continue;
      if ((k++ % stride) != 0 || !std::isfinite(p[x][2])) continue;
      pts.emplace_back(p[x][0], p[x][1], p[x][2]);
      if (w.background_seed.at<std::uint8_t>(y, x)) {
        ring_pts.push_back(pts.back());
      } else {
        near_pts.push_back(pts.back());
      }
    }
  }
  const Eigen::Vector3d up_camera =
      w.input.T_base_camera.linear().transpose() * Eigen::Vector3d::UnitZ();
  const double cos_tilt = std::cos(o.support_max_tilt_deg * M_PI / 180.0);
  const Eigen::Vector3d seed = w.seed_camera_m;
  // The fit's inlier threshold is tighter than the band, so no plane between the support and a
  // flat object's top holds both in its inliers.
  const double fit = std::min(o.support_inlier_m, o.support_fit_m);
  // A plane is accepted when its normal is within the tilt of up, the seed lies above its band,
  // and it holds at least `share` of the points `ref` (within the fit's threshold).
  auto accepts = [&](const std::vector<Eigen::Vector3d>& ref, double share) {
    const std::vector<Eigen::Vector3d>* points = &ref;  // outlives the fit
    return [points, share, &seed, &up_camera, cos_tilt, fit, &o](const oneclick_detail::Plane& h) {
      const double hs = h.n.dot(seed) + h.d;  // the seed's signed height
      const double sign = hs >= 0 ? 1.0 : -1.0;
      if (!(SeedHeightAccepted(std::abs(hs), o) && sign * h.n.dot(up_camera) >= cos_tilt)) {
        return false;
      }
      std::size_t in = 0;
      for (const Eigen::Vector3d& p : *points) in += std::abs(h.n.dot(p) + h.d) < fit;
      return static_cast<double>(in) >= share * static_cast<double>(points->size());
    };
  };
  // The support reaches beyond the object: a plane holding too little of the ring is one of the
  // object's faces (or a plane through it), not what it stands on.
  oneclick_detail::Plane plane = oneclick_detail::FitPlaneRansac(
      pts, fit, 7331u, accepts(ring_pts, o.support_min_ring_share), o.support_lo_ransac != 0);
  // support_near_min_share: no plane reaches the ring (the object stands on a raised platform
  // whose top lies inside the inner sphere): the plane holding that share of the points inside
  // the inner sphere, with the same tilt and seed-height tests; only its band is the support.
  bool near_only = false;
  if (!plane.valid && o.support_near_min_share > 0 && !near_pts.empty()) {
    plane = oneclick_detail::FitPlaneRansac(near_pts, fit, 7331u,
                                            accepts(near_pts, o.support_near_min_share),
                                            o.support_lo_ransac != 0);
    near_only = plane.valid;
  }
  if (!plane.valid) return cv::Mat();
  if (plane.n.dot(seed) + plane.d < 0) {
    plane.n = -plane.n;
    plane.d = -plane.d;
  }
  if (plane_out) *plane_out = plane;
  const double band = SupportBand(plane.n.dot(seed) + plane.d, o);
  if (band_out) *band_out = band;
  cv::Mat support(ws, CV_8U, cv::Scalar(0));
  for (int y = 0; y < ws.height; ++y) {
    const cv::Vec3f* p = w.points_camera.ptr<cv::Vec3f>(y);
    std::uint8_t* m = support.ptr<std::uint8_t>(y);
    for (int x = 0; x < ws.width; ++x) {
      if (w.outside.at<std::uint8_t>(y, x) || w.object_seed.at<std::uint8_t>(y, x) ||
          !std::isfinite(p[x][2])) {
        continue;
      }
      const double h = plane.n.dot(Eigen::Vector3d(p[x][0], p[x][1], p[x][2])) + plane.d;
      if (h < band && (!near_only || h > -band)) m[x] = 255;
    }
  }
  return support;
}

// The other objects' chapter-3 seeds (beyond the thesis; OneClickOptions::other_seed_min_share):
// CV_8U window mask (255) of the pixels outside `object_seed` of every supporting-plane seed of 3.3
// (DetectSeedsOnPlane on the window's features with the chapter-3 parameters) that holds fewer
// than other_seed_min_share of `object_seed`'s pixels. The seeds' largest size, max_seed_fraction
// of the image, is scaled to the window (an object filling a fifth of the window is no table).
// *own (may be null) gets the pixels of the remaining seeds, the clicked object's own (CV_8U
// window). With other_seed_max_size_ratio > 0, a seed holding at least the share that has more than
// that ratio times the pixels of the seed holding most of `object_seed` is another object's too,
// and *seed_out (may be null: no cut) gets `object_seed` without that seed's pixels (its part
// connected to the seed pixel); *seed_out stays empty when nothing is cut.
cv::Mat OtherObjectsSeeds(const oneclick_detail::Window& w, const cv::Mat& object_seed,
                          const OneClickOptions& o, cv::Mat* own, cv::Mat* seed_out) {
  const cv::Size ws = w.rect.size();
  const cv::Mat valid = segment_detail::ValidDepthMask(w.input.depth_m);
  SegmentParams p = o.ch3;
  p.max_seed_fraction =
      std::min(1.0, p.max_seed_fraction * static_cast<double>(w.image_size.area()) /
                        std::max(1, w.rect.area()));
  const SeedResult seeds =
      DetectSeedsOnPlane(w.features.depth_smoothed_m, w.input.camera, w.features.depth_gradient,
                         w.features.curvature, valid, p, w.input.confidence);
  cv::Mat others(ws, CV_8U, cv::Scalar(0));
  if (own) *own = cv::Mat(ws, CV_8U, cv::Scalar(0));
  if (seeds.objects == 0) return others;
  // Per seed: its pixels, and the object seed's pixels it holds.
  std::vector<int> held(static_cast<std::size_t>(seeds.objects) + 1, 0), size(held.size(), 0);
  for (int y = 0; y < ws.height; ++y) {
    const std::uint16_t* id = seeds.seeds.ptr<std::uint16_t>(y);
    const std::uint8_t* os = object_seed.ptr<std::uint8_t>(y);
    for (int x = 0; x < ws.width; ++x) {
      if (id[x] < 1 || id[x] > seeds.objects) continue;
      ++size[id[x]];
      if (os[x]) ++held[id[x]];
    }
  }
  const double min_held = o.other_seed_min_share * cv::countNonZero(object_seed);
  std::vector<char> ours(held.size(), 0);
  for (std::size_t k = 1; k < held.size(); ++k) ours[k] = held[k] > 0 && held[k] >= min_held;
  // other_seed_max_size_ratio: the seed holding most of the object seed is the clicked surface;
  // another seed reaching into the sphere that is more than the ratio times its size is a larger
  // neighbour (the book lying on the clicked one): it is another object's, and the object seed
  // is cut where it crosses into it.
  std::vector<char> cut(held.size(), 0);
  if (o.other_seed_max_size_ratio > 0 && seed_out) {
    std::size_t primary = 0;
    for (std::size_t k = 1; k < held.size(); ++k) {
      if (!primary || held[k] > held[primary]) primary = k;
    }
    bool any = false;
    for (std::size_t k = 1; k < held.size(); ++k) {
      if (k != primary && ours[k] && size[k] > o.other_seed_max_size_ratio * size[primary]) {
        cut[k] = 1;
        any = true;
      }
    }
    if (any) {
      cv::Mat kept = object_seed.clone();
      for (int y = 0; y < ws.height; ++y) {
        const std::uint16_t* id = seeds.seeds.ptr<std::uint16_t>(y);
        std::uint8_t* m = kept.ptr<std::uint8_t>(y);
        for (int x = 0; x < ws.width; ++x) {
          if (id[x] >= 1 && id[x] <= seeds.objects && cut[id[x]]) m[x] = 0;
        }
      }
      cv::Mat anchor(ws, CV_8U, cv::Scalar(0));
      cv::circle(anchor, w.seed_px, 2, cv::Scalar(255), -1);
      kept = oneclick_detail::KeepAnchoredComponents(kept, anchor);
      if (cv::countNonZero(kept) > 0) {
        *seed_out = kept;
        for (std::size_t k = 1; k < held.size(); ++k) {
          if (cut[k]) ours[k] = 0;
        }
      } else {
        std::fill(cut.begin(), cut.end(), 0);
      }
    }
  }
  const cv::Mat& kept_seed = seed_out && !seed_out->empty() ? *seed_out : object_seed;
  for (int y = 0; y < ws.height; ++y) {
    const std::uint16_t* id = seeds.seeds.ptr<std::uint16_t>(y);
    const std::uint8_t* os = kept_seed.ptr<std::uint8_t>(y);
    std::uint8_t* m = others.ptr<std::uint8_t>(y);
    std::uint8_t* mo = own ? own->ptr<std::uint8_t>(y) : nullptr;
    for (int x = 0; x < ws.width; ++x) {
      if (id[x] < 1 || id[x] > seeds.objects) continue;
      if (!ours[id[x]] && !os[x]) m[x] = 255;
      if (ours[id[x]] && mo) mo[x] = 255;
    }
  }
  return others;
}

// The clicked object's own plane seeds under its top face (beyond the thesis;
// OneClickOptions::own_seed_top_band_m > 0). Two objects standing side by side with level tops
// (touching-2's cans) can share one chapter-3 seed: their tops touch, and the depth joins them in
// a level bridge. Seen along the supporting plane's normal (a kTopViewCellM grid of the points of
// `own` and `object_seed`), the clicked top face is the object seed's cells within
// own_seed_top_band_m of the seed point's height (their component holding the seed point). It
// is taken as the top of the clicked object, which lies under it, when
//  - the seed point is at least own_seed_top_min_height_m above the support,
//  - the face covers at least kTopMinFaceM2 and kTopFill of its convex hull (a filled top, not
//    the ring a level band cuts out of a ball or a cup's rim),
//  - the level surface continues kTopOpenCells beyond at most own_seed_top_max_open of the
//    face's outline cells (the object seed holds the top whole but for an opening),
//  - kTopSeedInside of the object seed's points lie over the face's hull grown by kTopMarginM
//    (the "prism"), and beyond it lie level cells of at least kTopOtherFace of the face's cells,
//    whose largest inscribed disc is wider than the opening (a second top behind a neck, not
//    the rest of one long top).
// Then the pixels of `own` outside the prism (the object seed's excluded) are another object's.
// Returns `own` without them; *other_side (CV_8U window, 255) gets them. Nothing moves (own
// returned whole, *other_side empty) when a test fails or fewer than kTopMinMovedShare of
// `own` would move.
constexpr double kTopViewCellM = 0.0025;   // top-view grid cell: about 4 px at 0.7 m
constexpr int kTopOpenCells = 8;           // 2 cm of level surface beyond the face: open
constexpr double kTopMinFaceM2 = 0.0012;   // 12 cm^2 (a 6 cm can's top: 28 cm^2)
constexpr double kTopFill = 0.7;           // face cells / cells of its convex hull
constexpr double kTopMarginM = 0.005;      // the prism: the face's hull grown by 5 mm
constexpr double kTopSeedInside = 0.9;     // share of the object seed's points in the prism
constexpr double kTopOtherFace = 0.5;      // level cells beyond the prism / the face's cells
constexpr double kTopMinMovedShare = 0.2;  // share of `own` that must move
cv::Mat OwnSeedsUnderTopFace(const oneclick_detail::Window& w,
                             const oneclick_detail::Plane& support, const cv::Mat& object_seed,
                             const cv::Mat& own, const OneClickOptions& o, cv::Mat* other_side) {
  const cv::Size ws = own.size();
  *other_side = cv::Mat(ws, CV_8U, cv::Scalar(0));
  const int own_px = cv::countNonZero(own);
  if (!support.valid || o.own_seed_top_band_m <= 0 || own_px == 0) return own;
  // An orthonormal basis (e1, e2) of the plane; heights along n.
  const Eigen::Vector3d n = support.n.normalized();
  const Eigen::Vector3d a =
      std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d e1 = n.cross(a).normalized(), e2 = n.cross(e1);
  const double seed_h = n.dot(w.seed_camera_m) + support.d;
  if (seed_h < o.own_seed_top_min_height_m) return own;
  struct Proj {
    cv::Point px;
    Eigen::Vector2d t;  // position on the plane (m)
    bool level;         // within own_seed_top_band_m of the seed's height
  };
  std::vector<Proj> proj;
  double lo1 = std::numeric_limits<double>::max(), lo2 = lo1, hi1 = -lo1, hi2 = -lo1;
  for (int y = 0; y < ws.height; ++y) {
    const cv::Vec3f* p = w.points_camera.ptr<cv::Vec3f>(y);
    const std::uint8_t* mo = own.ptr<std::uint8_t>(y);
    const std::uint8_t* ms = object_seed.ptr<std::uint8_t>(y);
    for (int x = 0; x < ws.width; ++x) {
      if (!(mo[x] || ms[x]) || !std::isfinite(p[x][2])) continue;
      const Eigen::Vector3d q(p[x][0], p[x][1], p[x][2]);
      const Eigen::Vector2d t(q.dot(e1), q.dot(e2));
      lo1 = std::min(lo1, t.x());
      hi1 = std::max(hi1, t.x());
      lo2 = std::min(lo2, t.y());
      hi2 = std::max(hi2, t.y());
      proj.push_back(
          {cv::Point(x, y), t, std::abs(n.dot(q) + support.d - seed_h) <= o.own_seed_top_band_m});
    }
  }
  if (proj.empty()) return own;
  const int margin_cells = static_cast<int>(std::lround(kTopMarginM / kTopViewCellM));
  const int pad = std::max(margin_cells, kTopOpenCells) + 2;
  const int gw = static_cast<int>((hi1 - lo1) / kTopViewCellM) + 1 + 2 * pad;
  const int gh = static_cast<int>((hi2 - lo2) / kTopViewCellM) + 1 + 2 * pad;
  if (static_cast<double>(gw) * gh > 4e6) return own;  // a footprint this large is no object
  auto cell_of = [&](const Eigen::Vector2d& t) {
    return cv::Point(static_cast<int>((t.x() - lo1) / kTopViewCellM) + pad,
                     static_cast<int>((t.y() - lo2) / kTopViewCellM) + pad);
  };
  // face: level cells of the object seed; level: level cells of both masks.
  cv::Mat face(gh, gw, CV_8U, cv::Scalar(0)), level(gh, gw, CV_8U, cv::Scalar(0));
  for (const Proj& q : proj) {
    if (!q.level) continue;
    const cv::Point c = cell_of(q.t);
    level.at<std::uint8_t>(c) = 255;
    if (object_seed.at<std::uint8_t>(q.px)) face.at<std::uint8_t>(c) = 255;
  }
  const cv::Mat k3 = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3));
  cv::morphologyEx(face, face, cv::MORPH_CLOSE, k3);
  cv::morphologyEx(level, level, cv::MORPH_CLOSE, k3);
  const cv::Point seed_cell = cell_of({w.seed_camera_m.dot(e1), w.seed_camera_m.dot(e2)});
  cv::Mat anchor(gh, gw, CV_8U, cv::Scalar(0));
  cv::circle(anchor, seed_cell, 1, cv::Scalar(255), -1);
  face = oneclick_detail::KeepAnchoredComponents(face, anchor);
  const int face_n = cv::countNonZero(face);
  if (face_n * kTopViewCellM * kTopViewCellM < kTopMinFaceM2) return own;
  // The face's outline, and the outline cells where the level surface continues beyond it for
  // kTopOpenCells cells along a grid axis (a rim's own ring of side points in the band is
  // narrower).
  int outline = 0, open = 0;
  for (int y = 1; y + 1 < gh; ++y) {
    for (int x = 1; x + 1 < gw; ++x) {
      if (!face.at<std::uint8_t>(y, x)) continue;
      bool edge = false, cont = false;
      for (const cv::Point d :
           {cv::Point(1, 0), cv::Point(-1, 0), cv::Point(0, 1), cv::Point(0, -1)}) {
        if (face.at<std::uint8_t>(y + d.y, x + d.x)) continue;
        edge = true;
        bool all = true;
        for (int j = 1; j <= kTopOpenCells && all; ++j) {
          const cv::Point q(x + j * d.x, y + j * d.y);
          all = q.x >= 0 && q.y >= 0 && q.x < gw && q.y < gh && level.at<std::uint8_t>(q);
        }
        cont = cont || all;
      }
      outline += edge;
      open += cont;
    }
  }
  if (outline == 0 || open > o.own_seed_top_max_open * outline) return own;
  std::vector<cv::Point> face_cells, hull;
  cv::findNonZero(face, face_cells);
  cv::convexHull(face_cells, hull);
  cv::Mat prism(gh, gw, CV_8U, cv::Scalar(0));
  cv::fillConvexPoly(prism, hull, cv::Scalar(255));
  if (face_n < kTopFill * cv::countNonZero(prism)) return own;
  if (margin_cells > 0) {
    cv::dilate(prism, prism,
               cv::getStructuringElement(cv::MORPH_ELLIPSE,
                                         cv::Size(2 * margin_cells + 1, 2 * margin_cells + 1)));
  }
  int seed_n = 0, seed_in = 0;
  cv::Mat level_out(gh, gw, CV_8U, cv::Scalar(0));
  for (const Proj& q : proj) {
    const cv::Point c = cell_of(q.t);
    if (object_seed.at<std::uint8_t>(q.px)) {
      ++seed_n;
      seed_in += prism.at<std::uint8_t>(c) != 0;
    } else if (q.level && !prism.at<std::uint8_t>(c)) {
      level_out.at<std::uint8_t>(c) = 255;
    }
  }
  if (seed_in < kTopSeedInside * seed_n || cv::countNonZero(level_out) < kTopOtherFace * face_n) {
    return own;
  }
  // A neck: the level top beyond is wider (its largest inscribed disc, in cells) than the face's
  // opening onto it (its open outline cells).
  cv::Mat dist;
  cv::distanceTransform(level_out, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  double r_beyond = 0;
  cv::minMaxLoc(dist, nullptr, &r_beyond);
  if (2 * r_beyond <= open) return own;
  cv::Mat kept = own.clone();
  int moved = 0;
  for (const Proj& q : proj) {
    if (!own.at<std::uint8_t>(q.px) || object_seed.at<std::uint8_t>(q.px)) continue;
    if (prism.at<std::uint8_t>(cell_of(q.t))) continue;
    kept.at<std::uint8_t>(q.px) = 0;
    other_side->at<std::uint8_t>(q.px) = 255;
    ++moved;
  }
  if (moved < kTopMinMovedShare * own_px) {
    other_side->setTo(0);
    return own;
  }
  return kept;
}

// Hard background of the cut: the background ring, everything beyond the outer sphere and the
// supporting plane's band (`support`, may be empty).
cv::Mat NeverObject(const oneclick_detail::Window& w, const cv::Mat& support) {
  cv::Mat never = w.background_seed | w.outside;
  if (!support.empty()) never |= support;
  return never;
}

cv::Rect ActiveBox(const cv::Mat& never) {
  const cv::Rect b = cv::boundingRect(never == 0);
  if (b.area() == 0) return cv::Rect(0, 0, std::min(1, never.cols), std::min(1, never.rows));
  return cv::Rect(b.x - 1, b.y - 1, b.width + 2, b.height + 2) &
         cv::Rect(0, 0, never.cols, never.rows);
}

void ComputeRanges(Ch4Scene* s) {
  const SceneFeatures& f = s->w->features;
  for (int d = 0; d < s->td; ++d) {
    s->t_lo[d] = std::numeric_limits<float>::max();
    s->t_hi[d] = -s->t_lo[d];
  }
  float k_lo = std::numeric_limits<float>::max(), k_hi = -k_lo;
  for (int y = 0; y < f.texture.rows; ++y) {
    const float* t = f.texture.ptr<float>(y);
    const float* k = f.curvature.ptr<float>(y);
    const std::uint8_t* kv = f.curvature_valid.ptr<std::uint8_t>(y);
    for (int x = 0; x < f.texture.cols; ++x) {
      for (int d = 0; d < s->td; ++d) {
        s->t_lo[d] = std::min(s->t_lo[d], t[x * s->td + d]);
        s->t_hi[d] = std::max(s->t_hi[d], t[x * s->td + d]);
      }
      if (kv[x]) {
        k_lo = std::min(k_lo, k[x]);
        k_hi = std::max(k_hi, k[x]);
      }
    }
  }
  if (k_hi > k_lo) {
    s->k_lo = k_lo;
    s->k_hi = k_hi;
  }
}

// The KDE grids of BuildUnaries (ranges shared by the object and background models).
oneclick_detail::BinnedKde AppearanceKde(const Ch4Scene& s) {
  const float lo[3] = {0, 0, 0}, hi[3] = {256, 256, 256};
  return oneclick_detail::BinnedKde(s.ach, std::min(s.kde_bins, 32), lo, hi);
}
oneclick_detail::BinnedKde TextureKde(const Ch4Scene& s) {
  return oneclick_detail::BinnedKde(s.td, std::min(s.kde_bins, 32), s.t_lo, s.t_hi);
}
oneclick_detail::BinnedKde CurvatureKde(const Ch4Scene& s) {
  const float lo[1] = {s.k_lo}, hi[1] = {s.k_hi};
  return oneclick_detail::BinnedKde(1, 2 * s.kde_bins, lo, hi);
}

void ComputeBins(Ch4Scene* s) {
  const SceneFeatures& f = s->w->features;
  const auto ka = AppearanceKde(*s), kt = TextureKde(*s), kk = CurvatureKde(*s);
  const auto n =
      static_cast<std::size_t>(f.texture.rows) * static_cast<std::size_t>(f.texture.cols);
  s->bin_a.resize(n);
  s->bin_t.resize(n);
  s->bin_k.resize(n);
  std::size_t i = 0;
  for (int y = 0; y < f.texture.rows; ++y) {
    const float* a = s->lab.ptr<float>(y);
    const float* t = f.texture.ptr<float>(y);
    const float* k = f.curvature.ptr<float>(y);
    const std::uint8_t* kv = f.curvature_valid.ptr<std::uint8_t>(y);
    for (int x = 0; x < f.texture.cols; ++x, ++i) {
      s->bin_a[i] = static_cast<std::int32_t>(ka.Index(a + x * s->ach));
      s->bin_t[i] = static_cast<std::int32_t>(kt.Index(t + x * s->td));
      s->bin_k[i] = kv[x] ? static_cast<std::int32_t>(kk.Index(k + x)) : -1;
    }
  }
}

// rho of eq. 4.10 between pixels a and b of the window; texture from patches `off` px beyond
// each pixel along (a -> b) for neighbours (as the chapter-3 pairwise term), directly otherwise.
Eigen::Vector4d Rho(const Ch4Scene& s, cv::Point a, cv::Point b, int off) {
  const SceneFeatures& f = s.w->features;
  const int W = f.appearance.cols, H = f.appearance.rows;
  const std::uint8_t* pa = f.appearance.ptr<std::uint8_t>(a.y) + a.x * s.ach;
  const std::uint8_t* pb = f.appearance.ptr<std::uint8_t>(b.y) + b.x * s.ach;
  double da = 0;
  for (int c = 0; c < s.ach; ++c) {
    const double d = static_cast<double>(pa[c]) - pb[c];
    da += d * d;
  }
  const cv::Point step = b - a;
  const cv::Point ta(std::clamp(a.x - off * step.x, 0, W - 1),
                     std::clamp(a.y - off * step.y, 0, H - 1));
  const cv::Point tb(std::clamp(b.x + off * step.x, 0, W - 1),
                     std::clamp(b.y + off * step.y, 0, H - 1));
  const float* xa = f.texture.ptr<float>(ta.y) + ta.x * s.td;
  const float* xb = f.texture.ptr<float>(tb.y) + tb.x * s.td;
  double dt = 0;
  for (int d = 0; d < s.td; ++d) dt += (xa[d] - xb[d]) * (xa[d] - xb[d]);
  const float za = f.depth_smoothed_m.at<float>(a), zb = f.depth_smoothed_m.at<float>(b);
  const double dz = IsValidDepth(za) && IsValidDepth(zb) ? std::abs(za - zb) : 0.0;
  const cv::Vec3f na = s.normals.at<cv::Vec3f>(a), nb = s.normals.at<cv::Vec3f>(b);
  double th = 0;
  if (std::isfinite(na[0]) && std::isfinite(nb[0])) {
    th =
        NormalAngleCost(Eigen::Vector3d(na[0], na[1], na[2]), Eigen::Vector3d(nb[0], nb[1], nb[2]));
  }
  return {std::sqrt(da), std::sqrt(dt), dz, th};
}

int Junction(const Ch4Scene& s, cv::Point a, cv::Point b) {
  const cv::Vec3f na = s.normals.at<cv::Vec3f>(a), nb = s.normals.at<cv::Vec3f>(b);
  const cv::Vec3f pa = s.w->points_camera.at<cv::Vec3f>(a),
                  pb = s.w->points_camera.at<cv::Vec3f>(b);
  if (!std::isfinite(na[0]) || !std::isfinite(nb[0]) || !std::isfinite(pa[2]) ||
      !std::isfinite(pb[2])) {
    return static_cast<int>(JunctionType::kUndetermined);
  }
  // (sin 3 deg)^2: nearly parallel normals of one smooth surface are undetermined.
  return static_cast<int>(ClassifyJunction(
      Eigen::Vector3d(pa[0], pa[1], pa[2]), Eigen::Vector3d(na[0], na[1], na[2]),
      Eigen::Vector3d(pb[0], pb[1], pb[2]), Eigen::Vector3d(nb[0], nb[1], nb[2]), 2.7e-3));
}

void PrecomputeEdges(Ch4Scene* s, const cv::Mat& never) {
  const cv::Rect ab = s->active;
  s->edge_rho.assign(static_cast<std::size_t>(ab.area()) * 4, cv::Vec4f(0, 0, 0, 0));
  s->edge_type.assign(static_cast<std::size_t>(ab.area()) * 4, 255);
  // Rows in parallel: every edge writes its own slot.
  cv::parallel_for_(cv::Range(ab.y, ab.br().y), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      const std::uint8_t* n0 = never.ptr<std::uint8_t>(y);
      for (int x = ab.x; x < ab.br().x; ++x) {
        for (int c = 0; c < 4; ++c) {
          const int k = 4 + c;
          const int nx = x + kGridDx[k], ny = y + kGridDy[k];
          if (nx < ab.x || ny < ab.y || nx >= ab.br().x || ny >= ab.br().y) continue;
          if (n0[x] && never.at<std::uint8_t>(ny, nx)) continue;
          const cv::Point a(x, y), b(nx, ny);
          const std::size_t e = static_cast<std::size_t>((y - ab.y) * ab.width + (x - ab.x)) * 4 +
                                static_cast<std::size_t>(c);
          const Eigen::Vector4d r = Rho(*s, a, b, s->texture_offset_px);
          s->edge_rho[e] = cv::Vec4f(static_cast<float>(r[0]), static_cast<float>(r[1]),
                                     static_cast<float>(r[2]), static_cast<float>(r[3]));
          s->edge_type[e] = static_cast<std::uint8_t>(Junction(*s, a, b));
        }
      }
    }
  });
}

struct Ch4Models {
  cv::Mat cost_object, cost_background;  // CV_32F window
  oneclick_detail::EllipsoidModel ellipsoid;
};

// Unaries (eq. 4.2) from the object region `obj` and background region `bg` (CV_8U window),
// evaluated on the window rectangle `act` (the cut's: the active box, the only pixels the cut can
// label either way). *appearance_llr (may be null) gets the colour + texture part of the LLR on
// `act` (CV_32F, each term clamped).
Ch4Models BuildUnaries(const Ch4Scene& s, const cv::Mat& obj, const cv::Mat& bg,
                       const OneClickOptions& o, const cv::Rect& act,
                       cv::Mat* appearance_llr = nullptr) {
  const oneclick_detail::Window& w = *s.w;
  const cv::Size ws = obj.size();
  // Object and background models on the same grids (ComputeBins).
  oneclick_detail::BinnedKde ao = AppearanceKde(s), abg = AppearanceKde(s);
  oneclick_detail::BinnedKde to = TextureKde(s), tbg = TextureKde(s);
  oneclick_detail::BinnedKde ko = CurvatureKde(s), kbg = CurvatureKde(s);
  const int n_obj = cv::countNonZero(obj), n_bg = cv::countNonZero(bg);
  const int stride_o = std::max(1, n_obj / o.kde_max_samples);
  const int stride_b = std::max(1, n_bg / o.kde_max_samples);
  int io = 0, ib = 0;
  std::vector<Eigen::Vector3d> obj_pts, scene_pts;
  const int scene_stride = std::max(1, ws.area() / 20000);
  int is = 0;
  for (int y = 0; y < ws.height; ++y) {
    const std::uint8_t* mo = obj.ptr<std::uint8_t>(y);
    const std::uint8_t* mb = bg.ptr<std::uint8_t>(y);
    const cv::Vec3f* py = w.points_camera.ptr<cv::Vec3f>(y);
    const std::size_t row = static_cast<std::size_t>(y) * static_cast<std::size_t>(ws.width);
    for (int x = 0; x < ws.width; ++x) {
      const cv::Vec3f& p = py[x];
      const bool pv = std::isfinite(p[2]);
      if (pv && (is++ % scene_stride) == 0) scene_pts.emplace_back(p[0], p[1], p[2]);
      const std::size_t i = row + static_cast<std::size_t>(x);
      if (mo[x]) {
        if ((io++ % stride_o) != 0) continue;
        ao.AddBin(static_cast<std::size_t>(s.bin_a[i]));
        to.AddBin(static_cast<std::size_t>(s.bin_t[i]));
        if (s.bin_k[i] >= 0) ko.AddBin(static_cast<std::size_t>(s.bin_k[i]));
        if (pv) obj_pts.emplace_back(p[0], p[1], p[2]);
      } else if (mb[x]) {
        if ((ib++ % stride_b) != 0) continue;
        abg.AddBin(static_cast<std::size_t>(s.bin_a[i]));
        tbg.AddBin(static_cast<std::size_t>(s.bin_t[i]));
        if (s.bin_k[i] >= 0) kbg.AddBin(static_cast<std::size_t>(s.bin_k[i]));
      }
    }
  }
  const double bw = o.kde_bandwidth_bins;
  ao.Finish(bw);
  abg.Finish(bw);
  to.Finish(bw);
  tbg.Finish(bw);
  ko.Finish(2 * bw);
  kbg.Finish(2 * bw);
  if (o.ellipsoid_support_feet && s.support.valid) {
    // An object standing on the support reaches down to it: the region's feet on the plane join
    // the fit, so a region seeded on the top of an object gets an ellipsoid over its full height.
    const std::size_t n_region = obj_pts.size();
    obj_pts.reserve(2 * n_region);
    for (std::size_t i = 0; i < n_region; ++i) {
      const Eigen::Vector3d p = obj_pts[i];
      obj_pts.push_back(p - (s.support.n.dot(p) + s.support.d) * s.support.n);
    }
  }
  if (obj_pts.size() > 3000) {  // the fit needs a few thousand points at most
    std::vector<Eigen::Vector3d> sub;
    const std::size_t st = obj_pts.size() / 3000 + 1;
    for (std::size_t i = 0; i < obj_pts.size(); i += st) sub.push_back(obj_pts[i]);
    obj_pts.swap(sub);
  }
  Ch4Models m;
  m.ellipsoid = oneclick_detail::BuildEllipsoidModel(obj_pts, scene_pts, o.ellipsoid,
                                                     o.ellipsoid_min_sigma_fraction);
  m.cost_object = cv::Mat(act.size(), CV_32F);
  if (appearance_llr) *appearance_llr = cv::Mat(act.size(), CV_32F);
  m.cost_background = cv::Mat(act.size(), CV_32F);
  const bool use_k = ko.samples() > 0 && kbg.samples() > 0;
  const float max_llr = static_cast<float>(o.max_feature_llr);
  auto clampf = [max_llr](float v) { return std::clamp(v, -max_llr, max_llr); };
  // The quadric of eq. 4.5 as a symmetric 4x4 form on homogeneous points, with the sign of 4.3.
  Eigen::Matrix4d Q = Eigen::Matrix4d::Zero();
  if (m.ellipsoid.valid) {
    const auto& v = m.ellipsoid.ellipsoid.v;
    Q << v[0], v[5], v[4], v[6], v[5], v[1], v[3], v[7], v[4], v[3], v[2], v[8], v[6], v[7], v[8],
        v[9];
    Q *= m.ellipsoid.sign;
  }
  const float ew = static_cast<float>(o.ellipsoid_weight);
  for (int y = 0; y < act.height; ++y) {
    const int wy = y + act.y;
    const cv::Vec3f* py = w.points_camera.ptr<cv::Vec3f>(wy);
    float* co = m.cost_object.ptr<float>(y);
    float* cb = m.cost_background.ptr<float>(y);
    const std::size_t row = static_cast<std::size_t>(wy) * static_cast<std::size_t>(ws.width);
    for (int x = 0; x < act.width; ++x) {
      const int wx = x + act.x;
      const std::size_t i = row + static_cast<std::size_t>(wx);
      const auto ba = static_cast<std::size_t>(s.bin_a[i]),
                 bt = static_cast<std::size_t>(s.bin_t[i]);
      // Each feature contributes its -ln likelihood ratio (object minus background), clamped.
      float d = clampf(ao.NegLogBin(ba) - abg.NegLogBin(ba)) +
                clampf(to.NegLogBin(bt) - tbg.NegLogBin(bt));
      if (appearance_llr) appearance_llr->at<float>(y, x) = d;
      if (use_k && s.bin_k[i] >= 0) {
        const auto bk = static_cast<std::size_t>(s.bin_k[i]);
        d += clampf(ko.NegLogBin(bk) - kbg.NegLogBin(bk));
      }
      const cv::Vec3f& p = py[wx];
      if (m.ellipsoid.valid && std::isfinite(p[2])) {
        const Eigen::Vector4d ph(p[0], p[1], p[2], 1.0);
        const double F = ph.dot(Q * ph);
        d += ew * clampf(static_cast<float>(m.ellipsoid.NegLogRatio(F)));
      }
      co[x] = std::max(d, 0.0f);
      cb[x] = std::max(-d, 0.0f);
    }
  }
  return m;
}

struct Ch4Metric {
  DmlResult dml;
  Eigen::Vector4d scale = Eigen::Vector4d::Ones();
  int triplets = 0;
};

// Triplets (4.5): similar = 8-neighbour pairs inside the object region; dissimilar = a point of
// the background region found by walking radially outward from the object's centroid.
Ch4Metric LearnPairwise(const Ch4Scene& s, const cv::Mat& obj, const cv::Mat& bg,
                        const cv::Mat& bg_near, const OneClickOptions& o,
                        const std::array<Eigen::Matrix4d, 3>* init, std::uint32_t seed) {
  const cv::Size ws = obj.size();
  const cv::Moments mom = cv::moments(obj, true);
  const cv::Point2d c(mom.m10 / std::max(mom.m00, 1.0), mom.m01 / std::max(mom.m00, 1.0));
  // Similar pairs drawn at random (with replacement) from the region's 8-neighbour pairs.
  std::vector<cv::Point> region;
  for (int y = 0; y < ws.height; ++y) {
    const std::uint8_t* m = obj.ptr<std::uint8_t>(y);
    for (int x = 0; x < ws.width; ++x) {
      if (m[x]) region.emplace_back(x, y);
    }
  }
  std::mt19937 rng(seed);
  std::vector<DmlTriplet> triplets;
  std::vector<std::array<Eigen::Vector4d, 2>> raw;
  std::uniform_real_distribution<double> ang(0, 2 * M_PI);
  std::uniform_int_distribution<std::size_t> pick_px(0, region.empty() ? 0 : region.size() - 1);
  std::uniform_int_distribution<int> pick_dir(4, 7);
  // The thesis' similar pairs share a label, object or background (4.4.1): a share of the
  // triplets pairs two background neighbours with a point of the object region.
  const int n_bg_triplets =
      static_cast<int>(std::lround(o.dml_background_share * o.dml_max_triplets));
  const int n_obj_triplets = o.dml_max_triplets - n_bg_triplets;
  const int attempts = region.empty() ? 0 : 8 * o.dml_max_triplets;
  for (int attempt = 0; attempt < attempts; ++attempt) {
    if (static_cast<int>(triplets.size()) >= n_obj_triplets) break;
    const cv::Point p = region[pick_px(rng)];
    const int k = pick_dir(rng);
    const int nx = p.x + kGridDx[k], ny = p.y + kGridDy[k];
    if (nx < 0 || ny < 0 || nx >= ws.width || ny >= ws.height || !obj.at<std::uint8_t>(ny, nx)) {
      continue;
    }
    const cv::Point q(p.x + kGridDx[k], p.y + kGridDy[k]);
    cv::Point2d d(p.x - c.x, p.y - c.y);
    double len = std::hypot(d.x, d.y);
    if (len < 0.5) {
      const double a = ang(rng);
      d = {std::cos(a), std::sin(a)};
      len = 1;
    }
    d *= 1.0 / len;
    cv::Point l(-1, -1);
    int extra = -1;
    for (double t = 1; t < ws.width + ws.height; t += 1.0) {
      const cv::Point r(static_cast<int>(std::floor(p.x + d.x * t + 0.5)),
                        static_cast<int>(std::floor(p.y + d.y * t + 0.5)));
      if (r.x < 0 || r.y < 0 || r.x >= ws.width || r.y >= ws.height) break;
      if (extra < 0 && bg.at<std::uint8_t>(r) &&
          std::isfinite(s.w->points_camera.at<cv::Vec3f>(r)[2])) {
        extra = 2;  // two pixels past the region's edge, away from mixed boundary pixels
      }
      if (extra >= 0 && extra-- == 0) {
        if (bg.at<std::uint8_t>(r)) l = r;
        break;
      }
    }
    if (l.x < 0) continue;
    DmlTriplet t;
    t.type_similar = Junction(s, p, q);
    t.type_dissimilar = Junction(s, p, l);
    raw.push_back({Rho(s, p, q, s.texture_offset_px), Rho(s, p, l, 0)});
    triplets.push_back(t);
  }
  if (n_bg_triplets > 0 && !region.empty()) {
    std::vector<cv::Point> back;
    for (int y = 0; y < ws.height; ++y) {
      const std::uint8_t* m = bg_near.ptr<std::uint8_t>(y);
      const cv::Vec3f* pt = s.w->points_camera.ptr<cv::Vec3f>(y);
      for (int x = 0; x < ws.width; ++x) {
        if (m[x] && std::isfinite(pt[x][2])) back.emplace_back(x, y);
      }
    }
    std::uniform_int_distribution<std::size_t> pick_bg(0, back.empty() ? 0 : back.size() - 1);
    const std::size_t target = triplets.size() + static_cast<std::size_t>(n_bg_triplets);
    for (int attempt = 0; !back.empty() && attempt < 8 * n_bg_triplets; ++attempt) {
      if (triplets.size() >= target) break;
      const cv::Point p = back[pick_bg(rng)];
      const int k = pick_dir(rng);
      const cv::Point q(p.x + kGridDx[k], p.y + kGridDy[k]);
      if (q.x < 0 || q.y < 0 || q.x >= ws.width || q.y >= ws.height ||
          !bg_near.at<std::uint8_t>(q) || !std::isfinite(s.w->points_camera.at<cv::Vec3f>(q)[2])) {
        continue;
      }
      const cv::Point l = region[pick_px(rng)];
      DmlTriplet t;
      t.type_similar = Junction(s, p, q);
      t.type_dissimilar = Junction(s, p, l);
      raw.push_back({Rho(s, p, q, s.texture_offset_px), Rho(s, p, l, 0)});
      triplets.push_back(t);
    }
  }
  Ch4Metric m;
  // Normalise each feature to a maximum of 1 over the training pairs (4.5).
  Eigen::Vector4d mx = Eigen::Vector4d::Zero();
  for (const auto& r : raw) mx = mx.cwiseMax(r[0]).cwiseMax(r[1]);
  for (int i = 0; i < 4; ++i) m.scale[i] = mx[i] > 1e-12 ? 1.0 / mx[i] : 0.0;
  for (std::size_t i = 0; i < raw.size(); ++i) {
    triplets[i].rho_similar = raw[i][0].cwiseProduct(m.scale);
    triplets[i].rho_dissimilar = raw[i][1].cwiseProduct(m.scale);
  }
  m.triplets = static_cast<int>(triplets.size());
  m.dml = LearnMetric(triplets, o.dml, init);
  return m;
}

struct Ch4Cut {
  cv::Mat mask;
  double energy = 0;
};

// One cut on the active box (eq. 4.1 with the pairwise term of eq. 4.4 and the learned metric,
// concave-junction edges' weights times concave_weight_scale),
// built straight into `graph` (reused across iterations) and solved from the previous cut's flow
// (GridMaxFlow::Resolve: the same cut as a fresh solve); the mask comes back window-sized. The
// energy is the max-flow value plus the unaries' common part min(cost_object, cost_background)
// of the free pixels (the hard constraints are never violated: their t-links exceed every
// pixel's n-link sum).
Ch4Cut CutCh4(const Ch4Scene& s, const Ch4Models& models, const Ch4Metric& metric,
              const cv::Mat& never, const cv::Mat& hard_object, const OneClickOptions& o,
              GridGraph8<float>* graph, GridMaxFlow<float>* solver) {
  const oneclick_detail::Window& w = *s.w;
  const cv::Rect act = s.active;
  const int W = act.width, H = act.height;
  const auto n = static_cast<std::size_t>(W) * static_cast<std::size_t>(H);
  GridGraph8<float>& g = *graph;
  g.width = W;
  g.height = H;
  g.source_cap.assign(n, 0.0f);
  g.sink_cap.assign(n, 0.0f);
  g.arc_cap.assign(8 * n, 0.0f);
  std::array<Eigen::Matrix4f, 3> L;
  for (int a = 0; a < 3; ++a) {
    // Scale folded into the matrix: (S rho)' L (S rho) = rho' (S L S) rho.
    const Eigen::Matrix4d sl = metric.scale.asDiagonal() *
                               metric.dml.metrics[static_cast<std::size_t>(a)] *
                               metric.scale.asDiagonal();
    L[static_cast<std::size_t>(a)] = sl.cast<float>();
  }
  const float inv_nu = static_cast<float>(1.0 / o.nu), inv_t = static_cast<float>(1.0 / o.T);
  // Per JunctionType (convex, concave, undetermined): the factor on the edge weight.
  const float type_scale[3] = {1.0f, static_cast<float>(o.concave_weight_scale), 1.0f};
  // Depth steps (occluding contours): edges whose raw |z_i - z_j| exceeds depth_step_m.
  const float depth_step_m = o.depth_step_m > 0 ? static_cast<float>(o.depth_step_m)
                                                : std::numeric_limits<float>::infinity();
  const auto depth_step_scale = static_cast<float>(o.depth_step_weight_scale);
  // Rows in parallel: each of an edge's two arcs is written by that edge alone.
  cv::parallel_for_(cv::Range(0, H), [&](const cv::Range& rows) {
    for (int y = rows.start; y < rows.end; ++y) {
      for (int x = 0; x < W; ++x) {
        const int i = y * W + x;
        for (int c = 0; c < 4; ++c) {
          const std::size_t e = static_cast<std::size_t>(i) * 4 + static_cast<std::size_t>(c);
          const std::uint8_t t = s.edge_type[e];
          if (t == 255) continue;  // both ends hard background (or off the box): never cut
          const Eigen::Map<const Eigen::Vector4f> r(&s.edge_rho[e][0]);
          const float d2 = r.dot(L[t] * r);  // dist^2 of eq. 4.4 (eq. 4.9 squared)
          const float step = r[2] > depth_step_m ? depth_step_scale : 1.0f;  // r[2] = |z_i - z_j|
          g.AddSymmetric(i, 4 + c,
                         step * type_scale[t] * std::exp(-d2 * inv_nu) /
                             segment_detail::kEdgeLengthPx[c] * inv_t);
        }
      }
    }
  });
  cv::Mat hard(H, W, CV_8U, cv::Scalar(0));
  hard.setTo(2, never(act));
  if (!hard_object.empty()) hard.setTo(1, hard_object(act));
  const double common =
      segment_detail::SetTerminalLinks(hard, models.cost_object, models.cost_background, &g);
  Ch4Cut cut;
  cut.energy = solver->Resolve(g) + common;  // from the last iteration's flow
  const auto& side = solver->SourceSide();
  cut.mask = cv::Mat(w.rect.size(), CV_8U, cv::Scalar(0));
  for (int y = 0; y < H; ++y) {
    std::uint8_t* m = cut.mask.ptr<std::uint8_t>(y + act.y) + act.x;
    for (int x = 0; x < W; ++x) m[x] = side[static_cast<std::size_t>(y * W + x)] ? 255 : 0;
  }
  return cut;
}

// other_seed_readmit_llr: CV_8U window mask (255) of the pieces of `candidates` (the other
// objects' seeds inside the inner sphere; 8-connected components) whose mean appearance + texture
// LLR (eq. 4.2's colour and texture terms, each clamped) under the first models, the object seed
// and `own` against the ring and `support`, is below -other_seed_readmit_llr: they look like the
// clicked object and unlike its surroundings.
cv::Mat LooksLikeTheFirstRegion(const Ch4Scene& s, const cv::Mat& object_seed, const cv::Mat& own,
                                const cv::Mat& support, const cv::Mat& candidates,
                                const OneClickOptions& o) {
  cv::Mat out(candidates.size(), CV_8U, cv::Scalar(0));
  const cv::Rect box = cv::boundingRect(candidates);
  if (box.area() == 0) return out;
  cv::Mat obj = object_seed.clone();
  if (!own.empty()) obj |= own;
  cv::Mat bg = s.w->background_seed.clone();
  if (!support.empty()) bg |= support;
  cv::Mat llr;
  BuildUnaries(s, obj, bg, o, box, &llr);
  cv::Mat cc;
  const int n = cv::connectedComponents(candidates(box), cc, 8, CV_32S);
  std::vector<double> sum(static_cast<std::size_t>(n), 0.0);
  std::vector<int> count(static_cast<std::size_t>(n), 0);
  for (int y = 0; y < box.height; ++y) {
    const int* c = cc.ptr<int>(y);
    const float* l = llr.ptr<float>(y);
    for (int x = 0; x < box.width; ++x) {
      if (c[x] <= 0) continue;
      sum[static_cast<std::size_t>(c[x])] += l[x];
      ++count[static_cast<std::size_t>(c[x])];
    }
  }
  std::vector<std::uint8_t> keep(static_cast<std::size_t>(n), 0);
  for (std::size_t k = 1; k < keep.size(); ++k) {
    keep[k] = count[k] > 0 && sum[k] < -o.other_seed_readmit_llr * count[k] ? 255 : 0;
  }
  for (int y = 0; y < box.height; ++y) {
    const int* c = cc.ptr<int>(y);
    std::uint8_t* m = out.ptr<std::uint8_t>(y + box.y) + box.x;
    for (int x = 0; x < box.width; ++x) m[x] = keep[static_cast<std::size_t>(c[x])];
  }
  return out;
}

OneClickResult RunCh4(const oneclick_detail::Window& w, const OneClickOptions& o,
                      OneClickResult r) {
  auto t0 = Clock::now();
  Ch4Scene s;
  s.w = &w;
  oneclick_detail::Plane support_plane;
  double band_m = o.support_inlier_m;
  cv::Mat support = SupportMask(w, o, &support_plane, &band_m);
  // support_seed_clip_share > 0: the object seed without its points less than
  // min(support_inlier_m, share x the seed's height) above the support (the sphere around the top
  // of an object lower than object_seed_radius_m holds a disk of the table, which the first
  // models would learn as the object); they stay free pixels. Kept whole when nothing of it
  // connected to the seed pixel is left.
  cv::Mat object_seed = w.object_seed;
  if (!support.empty() && o.support_seed_clip_share > 0) {
    const double seed_h = support_plane.n.dot(w.seed_camera_m) + support_plane.d;
    const double clip_m = std::min(band_m, o.support_seed_clip_share * seed_h);
    cv::Mat high(support.size(), CV_8U, cv::Scalar(0));
    for (int y = 0; y < high.rows; ++y) {
      const cv::Vec3f* p = w.points_camera.ptr<cv::Vec3f>(y);
      std::uint8_t* m = high.ptr<std::uint8_t>(y);
      for (int x = 0; x < high.cols; ++x) {
        if (!std::isfinite(p[x][2])) continue;
        const Eigen::Vector3d q(p[x][0], p[x][1], p[x][2]);
        if (support_plane.n.dot(q) + support_plane.d >= clip_m) m[x] = 255;
      }
    }
    cv::Mat anchor(high.size(), CV_8U, cv::Scalar(0));
    cv::circle(anchor, w.seed_px, 2, cv::Scalar(255), -1);
    const cv::Mat kept = oneclick_detail::KeepAnchoredComponents(w.object_seed & high, anchor);
    if (cv::countNonZero(kept) > 0) object_seed = kept;
  }
  if (!support.empty() && o.support_seed_gap_m > 0) {
    support |= oneclick_detail::SeedSphereSupport(w, object_seed, support_plane, band_m,
                                                  o.support_seed_gap_m);
  }
  if (!support.empty()) support.setTo(0, object_seed);  // the kept seed is never hard background
  cv::Mat never = NeverObject(w, support);
  if (o.support_inlier_m > 0) {
    r.timings_s.emplace_back("support_plane", Since(t0));
    t0 = Clock::now();
  }
  // KDE bins of every window pixel (they do not depend on the regions; the other seeds' test
  // below reads them).
  w.features.appearance.convertTo(s.lab, CV_32F);
  s.ach = w.features.appearance.channels();
  s.td = w.features.texture.channels();
  s.texture_offset_px = o.ch3.texture_offset_px;
  s.kde_bins = o.kde_bins;
  s.support = support_plane;
  ComputeRanges(&s);
  ComputeBins(&s);
  const double t_bins = Since(t0);
  t0 = Clock::now();
  cv::Mat own_seeds;   // the clicked object's plane seeds (empty: not computed)
  cv::Mat readmitted;  // other_seed_readmit_llr: the other seeds' pieces taken as the object's
  if (o.other_seed_min_share > 0) {
    cv::Mat cut_seed;
    const cv::Mat others = OtherObjectsSeeds(w, object_seed, o, &own_seeds, &cut_seed);
    if (!cut_seed.empty()) object_seed = cut_seed;
    if (o.own_seed_top_band_m > 0) {
      // own_seed_top_band_m: a neighbour sharing the clicked object's plane seed beyond its top.
      cv::Mat other_side;
      own_seeds = OwnSeedsUnderTopFace(w, support_plane, object_seed, own_seeds, o, &other_side);
      never |= other_side & (object_seed == 0);
    }
    if (o.other_seed_readmit_llr > 0) {
      // other_seed_readmit_llr: the pieces that look like the first region are the clicked
      // object's (free, and in the first region).
      const cv::Mat readmit = LooksLikeTheFirstRegion(s, object_seed, own_seeds & (never == 0),
                                                      support, others & (never == 0), o);
      own_seeds |= readmit;
      never |= others - readmit;
      if (cv::countNonZero(readmit) > 0) readmitted = readmit;
    } else {
      never |= others;
    }
    r.timings_s.emplace_back("other_seeds", Since(t0));
    t0 = Clock::now();
  }
  if (support_plane.valid) {
    // To the base frame: n_b = R n_c, d_b = d_c - n_b . t.
    const Eigen::Vector3d nb = w.input.T_base_camera.linear() * support_plane.n;
    r.support_plane_base << nb, support_plane.d - nb.dot(w.input.T_base_camera.translation());
  }
  s.active = ActiveBox(never);
  {
    // Normals where an edge can be cut (the free pixels and their neighbours) and a few pixels
    // beyond, where the metric's dissimilar points lie (just past the region's edge).
    cv::Mat need;
    cv::dilate(never == 0, need, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(11, 11)));
    s.normals = HoughNormals(w.points_camera, o.normals, need);
  }
  r.timings_s.emplace_back("hough_normals", Since(t0));
  t0 = Clock::now();
  PrecomputeEdges(&s, never);
  r.timings_s.emplace_back("edge_features", t_bins + Since(t0));
  // The cut keeps its components holding a pixel of the object seed, or of a readmitted piece (a
  // piece of the object split off in the image by an object standing on it).
  const cv::Mat anchor = readmitted.empty() ? object_seed : (object_seed | readmitted);
  cv::Mat obj = object_seed.clone();
  // own_seed_first_region: the first models (KDEs, ellipsoid, metric) also learn the clicked
  // object's own plane seeds.
  if (o.own_seed_first_region && !own_seeds.empty()) obj |= own_seeds & (never == 0);
  // The first background models: the ring and the supporting plane's band (known before any cut).
  cv::Mat bg = w.background_seed.clone();
  if (!support.empty()) bg |= support;
  cv::Mat hard_object;  // set once a collapse was recovered
  const cv::Mat& bg_far = never;
  GridMaxFlow<float> solver;
  GridGraph8<float> graph;
  const std::array<Eigen::Matrix4d, 3>* init = nullptr;
  std::array<Eigen::Matrix4d, 3> last_metrics{};
  double t_models = 0, t_dml = 0, t_cut = 0;
  std::vector<cv::Mat> masks;  // after every iteration
  const int seed_px = cv::countNonZero(object_seed);
  r.outcome = OneClickOutcome::kIterationLimit;
  for (int it = 1; it <= o.max_iterations; ++it) {
    const auto t_it = Clock::now();
    OneClickIteration h;
    h.iteration = it;
    // Background model from the background region near the object (the ring at first).
    auto t1 = Clock::now();
    cv::Mat bg_model = bg;
    if (it > 1 && o.background_window_px > 0) {
      // Within about background_window_px of the region: a disk dilation in O(n), as the
      // Euclidean distance transform on a 4x coarser grid (any object pixel marks its cell).
      cv::Mat coarse, dist, near;
      cv::resize(obj, coarse, cv::Size((obj.cols + 3) / 4, (obj.rows + 3) / 4), 0, 0,
                 cv::INTER_AREA);
      cv::distanceTransform(coarse == 0, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
      cv::resize(dist <= o.background_window_px / 4.0, near, obj.size(), 0, 0, cv::INTER_NEAREST);
      bg_model = bg & near;
      if (cv::countNonZero(bg_model) < 50) bg_model = bg;
    }
    t_models += Since(t1);  // the background window
    // The region models and the metric read the same regions and nothing of each other: one
    // task each, on both cores (each timed on its own; they overlap in wall time).
    Ch4Models models;
    Ch4Metric metric;
    double s_models = 0, s_dml = 0;
    cv::parallel_for_(
        cv::Range(0, 2),
        [&](const cv::Range& tasks) {
          for (int task = tasks.start; task < tasks.end; ++task) {
            const auto t2 = Clock::now();
            if (task == 0) {
              models = BuildUnaries(s, obj, bg_model, o, s.active);
              s_models = Since(t2);
            } else {
              // Dissimilar points from the region known to be background: the ring and beyond.
              metric = LearnPairwise(s, obj, bg_far, bg_model, o, init,
                                     977u * static_cast<unsigned>(it));
              s_dml = Since(t2);
            }
          }
        },
        2);
    t_models += s_models;
    t_dml += s_dml;
    last_metrics = metric.dml.metrics;
    init = &last_metrics;
    r.metrics = metric.dml.metrics;
    r.rho_scale = metric.scale;
    if (models.ellipsoid.valid) r.ellipsoid = models.ellipsoid.ellipsoid;
    h.ellipsoid_k = models.ellipsoid.valid ? models.ellipsoid.ellipsoid.k : 0.0;
    h.dml_triplets = metric.triplets;
    h.dml_violations = metric.dml.violations;
    h.dml_loss = metric.dml.objective;
    t1 = Clock::now();
    Ch4Cut cut = CutCh4(s, models, metric, never, hard_object, o, &graph, &solver);
    cv::Mat mask = oneclick_detail::KeepAnchoredComponents(cut.mask, anchor);
    // Collapse (figure 4.11): the cut dropped the object seed. Recover by re-cutting with the
    // object seed as a hard constraint (kept for the remaining iterations).
    const int kept_seed = cv::countNonZero(mask & object_seed);
    if (kept_seed < o.collapse_fraction * seed_px) {
      r.collapse_detected = true;
      h.event = "collapse";
      hard_object = object_seed;
      cut = CutCh4(s, models, metric, never, hard_object, o, &graph, &solver);
      mask = oneclick_detail::KeepAnchoredComponents(cut.mask, anchor);
      h.event += cv::countNonZero(mask) > 0 ? ", recovered (object seed hard)" : ", not recovered";
    }
    t_cut += Since(t1);
    r.unary_llr = cv::Mat(w.rect.size(), CV_32F, cv::Scalar(0));
    r.unary_llr(s.active) += models.cost_object - models.cost_background;
    h.energy = cut.energy;
    h.object_px = cv::countNonZero(mask);
    h.changed_px = cv::countNonZero(mask != obj);
    h.seconds = Since(t_it);
    masks.push_back(mask);
    // Non-converging growth (figure 4.12): the region spills into the background ring (a large
    // share of its outline touches it), or it is still growing fast at the iteration limit.
    // Recover by rolling back to the region before the growth.
    const int n = static_cast<int>(masks.size());
    const bool changing = h.changed_px >= o.converged_fraction * std::max(h.object_px, seed_px);
    cv::Mat grown, eroded;
    cv::dilate(mask, grown, cv::Mat());
    cv::erode(mask, eroded, cv::Mat());
    const int contact = cv::countNonZero(grown & w.background_seed);
    const int outline = std::max(1, cv::countNonZero(mask - eroded));
    const bool spill = changing && contact > o.spill_fraction * outline;
    bool runaway = false;
    if (changing && it == o.max_iterations && n > o.growth_window) {
      const int before = cv::countNonZero(masks[static_cast<std::size_t>(n - 1 - o.growth_window)]);
      runaway = h.object_px > o.growth_factor * std::max(before, 1);
    }
    if ((spill || runaway) && n > 1) {
      r.growth_detected = true;
      h.event += std::string(h.event.empty() ? "" : ", ") +
                 (spill ? "growth into the background ring" : "growth without converging") +
                 ", rolled back";
      r.history.push_back(h);
      const int back = spill ? 1 : o.growth_window;
      obj = masks[static_cast<std::size_t>(std::max(0, n - 1 - back))];
      r.outcome = OneClickOutcome::kGrowthRecovered;
      break;
    }
    r.history.push_back(h);
    obj = mask;
    bg = 255 - mask;
    bg.setTo(0, w.outside);
    if (!changing) {
      r.outcome = OneClickOutcome::kConverged;
      break;
    }
  }
  if (r.collapse_detected && r.outcome != OneClickOutcome::kGrowthRecovered) {
    r.outcome =
        cv::countNonZero(obj) > 0 ? OneClickOutcome::kCollapseRecovered : OneClickOutcome::kFailed;
  }
  r.mask = obj;
  r.timings_s.emplace_back("models", t_models);
  r.timings_s.emplace_back("dml", t_dml);
  r.timings_s.emplace_back("edges_and_cuts", t_cut);
  return r;
}

// ---- chapter 3 ----

// The chapter-3 method as in thesis table 4.2: the automatic pipeline (segment.hpp) on the whole
// view, and the object whose label covers the seed. When no object covers it (no seed found
// there), the chapter-3 energy (models, pairwise term, one cut) from the one-click seeds.
OneClickResult RunCh3(const SegmentInput& in, const oneclick_detail::Window& w,
                      const OneClickOptions& o, OneClickResult r) {
  auto t0 = Clock::now();
  const SegmentResult all = Segment(in, o.ch3);
  const std::uint16_t id = all.labels.at<std::uint16_t>(r.seed_px);
  OneClickIteration h;
  h.iteration = 1;
  if (id != 0) {
    r.mask = all.labels(w.rect) == id;
    h.event = "chapter-3 object " + std::to_string(id);
    h.energy = all.objects[static_cast<std::size_t>(id - 1)].energy;
  } else {
    SeedResult seeds;
    seeds.seeds = cv::Mat(w.rect.size(), CV_16U, cv::Scalar(0));
    seeds.seeds.setTo(kBackgroundSeed, w.background_seed | w.outside);
    seeds.seeds.setTo(1, w.object_seed);
    seeds.objects = 1;
    SegmentParams p = FeatureParams(o);
    p.band_px = std::max(w.rect.width, w.rect.height);  // the window bounds the object
    p.background_window_px = 0;
    const ObjectProblem problem = segment_detail::BuildObjectProblem(w.features, seeds, 1, p);
    const cv::Mat cut = CutObject(problem, p.T, p.nu, nullptr);
    cv::Mat mask(w.rect.size(), CV_8U, cv::Scalar(0));
    cut.copyTo(mask(problem.roi));
    r.mask = oneclick_detail::KeepAnchoredComponents(mask, w.object_seed);
    h.event = "no chapter-3 object at the seed: one cut from the one-click seeds";
    h.energy = problem.Energy(cut, p.T, p.nu);
  }
  h.object_px = cv::countNonZero(r.mask);
  h.changed_px = h.object_px;
  h.seconds = Since(t0);
  r.history.push_back(h);
  r.outcome = OneClickOutcome::kConverged;
  r.timings_s.emplace_back("chapter3", Since(t0));
  return r;
}

}  // namespace

namespace oneclick_detail {

// OneClickOptions::support_seed_gap_m (contract in oneclick_internal.hpp).
cv::Mat SeedSphereSupport(const Window& w, const cv::Mat& kept_seed, const Plane& plane,
                          double band_m, double gap_m) {
  const double gap_px = gap_m * w.input.camera.fx / w.seed_camera_m.z();
  cv::Mat dist;
  cv::distanceTransform(kept_seed == 0, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  cv::Mat out(kept_seed.size(), CV_8U, cv::Scalar(0));
  for (int y = 0; y < out.rows; ++y) {
    const cv::Vec3f* p = w.points_camera.ptr<cv::Vec3f>(y);
    const std::uint8_t* sphere = w.object_seed.ptr<std::uint8_t>(y);
    const float* d = dist.ptr<float>(y);
    std::uint8_t* m = out.ptr<std::uint8_t>(y);
    for (int x = 0; x < out.cols; ++x) {
      if (!sphere[x] || !(d[x] > gap_px) || !std::isfinite(p[x][2])) continue;
      const double h = plane.n.dot(Eigen::Vector3d(p[x][0], p[x][1], p[x][2])) + plane.d;
      if (h < band_m) m[x] = 255;
    }
  }
  return out;
}

cv::Mat KeepAnchoredComponents(const cv::Mat& mask, const cv::Mat& anchor) {
  cv::Mat cc;
  const int n = cv::connectedComponents(mask, cc, 8, CV_32S);
  std::vector<std::uint8_t> keep(static_cast<std::size_t>(n), 0);
  for (int y = 0; y < mask.rows; ++y) {
    const int* c = cc.ptr<int>(y);
    const std::uint8_t* a = anchor.ptr<std::uint8_t>(y);
    for (int x = 0; x < mask.cols; ++x) {
      if (a[x] && c[x] > 0) keep[static_cast<std::size_t>(c[x])] = 1;
    }
  }
  cv::Mat out(mask.size(), CV_8U, cv::Scalar(0));
  for (int y = 0; y < mask.rows; ++y) {
    const int* c = cc.ptr<int>(y);
    std::uint8_t* o = out.ptr<std::uint8_t>(y);
    for (int x = 0; x < mask.cols; ++x) o[x] = keep[static_cast<std::size_t>(c[x])] ? 255 : 0;
  }
  return out;
}

}  // namespace oneclick_detail

const char* OneClickMethodName(OneClickMethod m) {
  switch (m) {
    case OneClickMethod::kChapter4:
      return "ch4";
    case OneClickMethod::kChapter3:
      return "ch3";
    case OneClickMethod::kBk2010:
      return "bk2010";
  }
  return "?";
}

bool ParseOneClickMethod(const std::string& name, OneClickMethod* m) {
  for (OneClickMethod c :
       {OneClickMethod::kChapter4, OneClickMethod::kChapter3, OneClickMethod::kBk2010}) {
    if (name == OneClickMethodName(c)) {
      *m = c;
      return true;
    }
  }
  return false;
}

const char* OneClickOutcomeName(OneClickOutcome o) {
  switch (o) {
    case OneClickOutcome::kConverged:
      return "converged";
    case OneClickOutcome::kIterationLimit:
      return "iteration_limit";
    case OneClickOutcome::kCollapseRecovered:
      return "collapse_recovered";
    case OneClickOutcome::kGrowthRecovered:
      return "growth_recovered";
    case OneClickOutcome::kFailed:
      return "failed";
  }
  return "?";
}

bool OneClickOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = "one-click options: " + m;
    return false;
  };
  if (!(object_seed_radius_m > 0)) return fail("object_seed_radius_m must be positive");
  if (!(background_inner_m > object_seed_radius_m) || !(background_outer_m > background_inner_m) ||
      !std::isfinite(background_outer_m)) {
    return fail("need object_seed_radius_m < background_inner_m < background_outer_m");
  }
  if (!(ch4_object_seed_radius_m >= 0) || !(ch4_object_seed_radius_m < background_inner_m)) {
    return fail("need 0 <= ch4_object_seed_radius_m < background_inner_m");
  }
  if (!(crop_margin_px >= 0)) return fail("crop_margin_px must be >= 0");
  if (seed_search_px < 0 || seed_search_px > 100) return fail("seed_search_px must be in [0, 100]");
  if (!(T > 0) || !(nu > 0) || !std::isfinite(T) || !std::isfinite(nu)) {
    return fail("T and nu must be positive");
  }
  if (max_iterations < 1 || max_iterations > 100) return fail("max_iterations must be in [1, 100]");
  if (!(converged_fraction >= 0 && converged_fraction < 1)) {
    return fail("converged_fraction must be in [0, 1)");
  }
  if (!features.IsValid(error)) return false;
  if (texture_dims < 1 || texture_dims > 3) return fail("texture_dims must be in [1, 3]");
  if (texture_downsample < 1 || texture_downsample > 8) {
    return fail("texture_downsample must be in [1, 8]");
  }
  if (depth_median_ksize != 1 && depth_median_ksize != 3 && depth_median_ksize != 5) {
    return fail("depth_median_ksize must be 1, 3 or 5");
  }
  if (!normals.IsValid(error) || !ellipsoid.IsValid(error) || !dml.IsValid(error)) return false;
  if (kde_bins < 4 || kde_bins > 128) return fail("kde_bins must be in [4, 128]");
  if (!(kde_bandwidth_bins >= 0)) return fail("kde_bandwidth_bins must be >= 0");
  if (kde_max_samples < 100) return fail("kde_max_samples must be >= 100");
  if (!(ellipsoid_weight >= 0) || !(ellipsoid_min_sigma_fraction >= 0) || !(max_feature_llr > 0)) {
    return fail("ellipsoid_weight, ellipsoid_min_sigma_fraction >= 0, max_feature_llr > 0");
  }
  if (background_window_px < 0) return fail("background_window_px must be >= 0");
  if (!(support_inlier_m >= 0) || !(support_max_tilt_deg >= 0 && support_max_tilt_deg <= 90) ||
      !(support_min_ring_share >= 0 && support_min_ring_share <= 1) || !(support_fit_m > 0)) {
    return fail(
        "support_inlier_m must be >= 0, support_max_tilt_deg in [0, 90], support_min_ring_share "
        "in [0, 1], support_fit_m > 0");
  }
  if ((support_lo_ransac != 0 && support_lo_ransac != 1) ||
      !(support_seed_clip_share >= 0 && support_seed_clip_share <= 1) ||
      !(support_near_min_share >= 0 && support_near_min_share <= 1)) {
    return fail(
        "support_lo_ransac must be 0 or 1, support_seed_clip_share and support_near_min_share in "
        "[0, 1]");
  }
  if (!(support_min_band_m >= 0 && std::isfinite(support_min_band_m)) ||
      !(support_seed_gap_m >= 0 && std::isfinite(support_seed_gap_m))) {
    return fail("support_min_band_m and support_seed_gap_m must be >= 0");
  }
  if (!(depth_step_m >= 0) || !(depth_step_weight_scale > 0 && depth_step_weight_scale <= 1)) {
    return fail("need depth_step_m >= 0 and depth_step_weight_scale in (0, 1]");
  }
  if (!(other_seed_max_size_ratio >= 0 && std::isfinite(other_seed_max_size_ratio))) {
    return fail("other_seed_max_size_ratio must be >= 0");
  }
  if (!(other_seed_readmit_llr >= 0 && std::isfinite(other_seed_readmit_llr))) {
    return fail("other_seed_readmit_llr must be >= 0");
  }
  if (!(other_seed_min_share >= 0 && other_seed_min_share <= 1) ||
      (own_seed_first_region != 0 && own_seed_first_region != 1)) {
    return fail("other_seed_min_share must be in [0, 1], own_seed_first_region 0 or 1");
  }
  if (!(own_seed_top_band_m >= 0 && std::isfinite(own_seed_top_band_m)) ||
      !(own_seed_top_max_open >= 0 && own_seed_top_max_open <= 1) ||
      !std::isfinite(own_seed_top_min_height_m)) {
    return fail(
        "own_seed_top_band_m must be >= 0, own_seed_top_max_open in [0, 1], "
        "own_seed_top_min_height_m finite");
  }
  if (!(concave_weight_scale > 0 && concave_weight_scale <= 10)) {
    return fail("concave_weight_scale must be in (0, 10]");
  }
  if (dml_max_triplets < 10) return fail("dml_max_triplets must be >= 10");
  if (!(dml_background_share >= 0 && dml_background_share <= 0.9)) {
    return fail("dml_background_share must be in [0, 0.9]");
  }
  if (!(collapse_fraction > 0 && collapse_fraction <= 1)) {
    return fail("collapse_fraction must be in (0, 1]");
  }
  if (!(growth_factor > 1) || growth_window < 1 || !(spill_fraction > 0)) {
    return fail("growth_factor must be > 1, growth_window >= 1, spill_fraction > 0");
  }
  if (!ch3.IsValid(error)) return false;
  if (bk_iterations < 1 || !(bk_smoothness >= 0) || !(bk_plane_sigma_m > 0) || bk_colour_bins < 2 ||
      bk_colour_bins > 64) {
    return fail("bk2010: iterations >= 1, smoothness >= 0, plane sigma > 0, bins in [2, 64]");
  }
  return true;
}

namespace {

// The keys of oneclick_params.yaml (SetOneClickOption).
std::vector<param_detail::ParamRef> Refs(OneClickOptions& o) {
  return {
      {"object_seed_radius_m", &o.object_seed_radius_m, nullptr, nullptr},
      {"ch4_object_seed_radius_m", &o.ch4_object_seed_radius_m, nullptr, nullptr},
      {"background_inner_m", &o.background_inner_m, nullptr, nullptr},
      {"background_outer_m", &o.background_outer_m, nullptr, nullptr},
      {"crop_margin_px", &o.crop_margin_px, nullptr, nullptr},
      {"seed_search_px", nullptr, &o.seed_search_px, nullptr},
      {"T", &o.T, nullptr, nullptr},
      {"nu", &o.nu, nullptr, nullptr},
      {"max_iterations", nullptr, &o.max_iterations, nullptr},
      {"converged_fraction", &o.converged_fraction, nullptr, nullptr},
      {"features_median_ksize", nullptr, &o.features.median_ksize, nullptr},
      {"features_texture_smooth_sigma_px", &o.features.texture_smooth_sigma_px, nullptr, nullptr},
      {"features_patch_norm_sigma_px", &o.features.patch_norm_sigma_px, nullptr, nullptr},
      {"features_curvature_half_window_px", nullptr, &o.features.curvature_half_window_px, nullptr},
      {"features_curvature_min_points", nullptr, &o.features.curvature_min_points, nullptr},
      {"texture_dims", nullptr, &o.texture_dims, nullptr},
      {"texture_downsample", nullptr, &o.texture_downsample, nullptr},
      {"depth_median_ksize", nullptr, &o.depth_median_ksize, nullptr},
      {"normals_half_window_px", nullptr, &o.normals.half_window_px, nullptr},
      {"normals_triangles", nullptr, &o.normals.triangles, nullptr},
      {"normals_bins", nullptr, &o.normals.bins, nullptr},
      {"normals_min_points", nullptr, &o.normals.min_points, nullptr},
      {"normals_min_edge_fraction", &o.normals.min_edge_fraction, nullptr, nullptr},
      {"kde_bins", nullptr, &o.kde_bins, nullptr},
      {"kde_bandwidth_bins", &o.kde_bandwidth_bins, nullptr, nullptr},
      {"kde_max_samples", nullptr, &o.kde_max_samples, nullptr},
      {"ellipsoid_k_min", &o.ellipsoid.k_min, nullptr, nullptr},
      {"ellipsoid_k_max", &o.ellipsoid.k_max, nullptr, nullptr},
      {"ellipsoid_k_step", &o.ellipsoid.k_step, nullptr, nullptr},
      {"ellipsoid_min_points", nullptr, &o.ellipsoid.min_points, nullptr},
      {"ellipsoid_weight", &o.ellipsoid_weight, nullptr, nullptr},
      {"ellipsoid_min_sigma_fraction", &o.ellipsoid_min_sigma_fraction, nullptr, nullptr},
      {"max_feature_llr", &o.max_feature_llr, nullptr, nullptr},
      {"background_window_px", nullptr, &o.background_window_px, nullptr},
      {"support_inlier_m", &o.support_inlier_m, nullptr, nullptr},
      {"support_max_tilt_deg", &o.support_max_tilt_deg, nullptr, nullptr},
      {"support_min_ring_share", &o.support_min_ring_share, nullptr, nullptr},
      {"support_fit_m", &o.support_fit_m, nullptr, nullptr},
      {"support_lo_ransac", nullptr, &o.support_lo_ransac, nullptr},
      {"support_near_min_share", &o.support_near_min_share, nullptr, nullptr},
      {"support_seed_clip_share", &o.support_seed_clip_share, nullptr, nullptr},
      {"support_min_band_m", &o.support_min_band_m, nullptr, nullptr},
      {"support_seed_gap_m", &o.support_seed_gap_m, nullptr, nullptr},
      {"ellipsoid_support_feet", nullptr, &o.ellipsoid_support_feet, nullptr},
      {"concave_weight_scale", &o.concave_weight_scale, nullptr, nullptr},
      {"depth_step_m", &o.depth_step_m, nullptr, nullptr},
      {"depth_step_weight_scale", &o.depth_step_weight_scale, nullptr, nullptr},
      {"other_seed_min_share", &o.other_seed_min_share, nullptr, nullptr},
      {"other_seed_max_size_ratio", &o.other_seed_max_size_ratio, nullptr, nullptr},
      {"own_seed_first_region", nullptr, &o.own_seed_first_region, nullptr},
      {"other_seed_readmit_llr", &o.other_seed_readmit_llr, nullptr, nullptr},
      {"own_seed_top_band_m", &o.own_seed_top_band_m, nullptr, nullptr},
      {"own_seed_top_max_open", &o.own_seed_top_max_open, nullptr, nullptr},
      {"own_seed_top_min_height_m", &o.own_seed_top_min_height_m, nullptr, nullptr},
      {"dml_mu", &o.dml.mu, nullptr, nullptr},
      {"dml_eta", &o.dml.eta, nullptr, nullptr},
      {"dml_iterations", nullptr, &o.dml.iterations, nullptr},
      {"dml_tolerance", &o.dml.tolerance, nullptr, nullptr},
      {"dml_max_triplets", nullptr, &o.dml_max_triplets, nullptr},
      {"dml_background_share", &o.dml_background_share, nullptr, nullptr},
      {"collapse_fraction", &o.collapse_fraction, nullptr, nullptr},
      {"spill_fraction", &o.spill_fraction, nullptr, nullptr},
      {"growth_factor", &o.growth_factor, nullptr, nullptr},
      {"growth_window", nullptr, &o.growth_window, nullptr},
      {"bk_iterations", nullptr, &o.bk_iterations, nullptr},
      {"bk_smoothness", &o.bk_smoothness, nullptr, nullptr},
      {"bk_plane_sigma_m", &o.bk_plane_sigma_m, nullptr, nullptr},
      {"bk_colour_bins", nullptr, &o.bk_colour_bins, nullptr},
  };
}

}  // namespace

bool SetOneClickOption(OneClickOptions* options, const std::string& key, double value,
                       std::string* error) {
  return param_detail::SetParam(Refs(*options), "one-click options", key, value, error);
}

std::vector<std::pair<std::string, double>> OneClickOptionsToKeyValues(
    const OneClickOptions& options) {
  OneClickOptions copy = options;
  return param_detail::KeyValues(Refs(copy));
}

OneClickResult SegmentAtPixel(const SegmentInput& in, int u, int v, const OneClickOptions& o) {
  const auto t_all = Clock::now();
  std::string error;
  if (!o.IsValid(&error)) throw std::invalid_argument(error);
  if (in.image.size() != in.camera.size() || in.image.depth() != CV_8U ||
      (in.image.channels() != 1 && in.image.channels() != 3)) {
    throw std::invalid_argument("segment: image must be 8-bit gray or BGR of the camera size");
  }
  OneClickResult r;
  r.method = o.method;
  r.seed_px = cv::Point(u, v);
  const bool ch4 = o.method == OneClickMethod::kChapter4;
  const double seed_radius_m =
      ch4 && o.ch4_object_seed_radius_m > 0 ? o.ch4_object_seed_radius_m : o.object_seed_radius_m;
  const oneclick_detail::Window w = MakeWindow(
      in, u, v, o, seed_radius_m, o.method != OneClickMethod::kBk2010, ch4, &r.timings_s);
  r.window = w.rect;
  r.seed_depth_px = w.depth_px;
  r.seed_point_base_m = in.T_base_camera * w.seed_camera_m;
  switch (o.method) {
    case OneClickMethod::kChapter4:
      r = RunCh4(w, o, std::move(r));
      break;
    case OneClickMethod::kChapter3:
      r = RunCh3(in, w, o, std::move(r));
      break;
    case OneClickMethod::kBk2010: {
      const auto t0 = Clock::now();
      r.mask = oneclick_detail::SegmentBk2010(w, o, &r.history);
      r.outcome = OneClickOutcome::kConverged;
      if (!r.history.empty() &&
          r.history.back().changed_px >=
              o.converged_fraction * std::max(r.history.back().object_px, 1)) {
        r.outcome = OneClickOutcome::kIterationLimit;
      }
      r.timings_s.emplace_back("bk2010", Since(t0));
      break;
    }
  }
  // Back to the whole image; the object's points, centroid and box.
  const auto t0 = Clock::now();
  cv::Mat full(in.camera.size(), CV_8U, cv::Scalar(0));
  r.mask.copyTo(full(w.rect));
  r.mask = full;
  r.points_base = DepthToPointsBase(in.depth_m, in.camera, in.T_base_camera);
  std::vector<Eigen::Vector3d> pts;
  r.pixels = cv::countNonZero(r.mask);
  r.bbox_px = r.pixels > 0 ? cv::boundingRect(r.mask) : cv::Rect();
  for (int y = w.rect.y; y < w.rect.y + w.rect.height; ++y) {
    for (int x = w.rect.x; x < w.rect.x + w.rect.width; ++x) {
      if (!r.mask.at<std::uint8_t>(y, x)) continue;
      const cv::Vec3f p = r.points_base.at<cv::Vec3f>(y, x);
      if (std::isfinite(p[0])) pts.emplace_back(p[0], p[1], p[2]);
    }
  }
  r.points = static_cast<int>(pts.size());
  if (!pts.empty()) {
    Eigen::Vector3d m = Eigen::Vector3d::Zero();
    for (const auto& p : pts) m += p;
    r.centroid_base_m = m / static_cast<double>(pts.size());
  }
  r.box_base = segment_detail::PcaBox(pts);
  const int iters = static_cast<int>(r.history.size());
  r.message = std::string(OneClickMethodName(o.method)) + ": " + std::to_string(r.pixels) +
              " px after " + std::to_string(iters) + " iteration" + (iters == 1 ? "" : "s") + ", " +
              OneClickOutcomeName(r.outcome);
  if (r.seed_depth_px != r.seed_px) {
    r.message += "; no depth under the click, seeded at the nearest pixel with depth (" +
                 std::to_string(r.seed_depth_px.x) + ", " + std::to_string(r.seed_depth_px.y) + ")";
  }
  if (r.support_plane_base.head<3>().squaredNorm() > 0) {
    r.message += "; the supporting plane kept out";
  }
  if (r.collapse_detected) r.message += "; the region collapsed and was re-cut with a hard seed";
  if (r.growth_detected) r.message += "; non-converging growth, rolled back";
  r.timings_s.emplace_back("object", Since(t0));
  r.total_seconds = Since(t_all);
  return r;
}

}  // namespace armeye
