// Object seeds (thesis 3.3) and the supporting-plane seeds (SeedMethod::kPlane).
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include "armeye/perception/segment.hpp"
#include "segment_internal.hpp"

namespace armeye {
namespace {

void CheckSeedInputs(const cv::Mat& depth_gradient, const cv::Mat& curvature,
                     const cv::Mat& depth_valid, const SegmentParams& params) {
  if (depth_gradient.type() != CV_32F || curvature.type() != CV_32F ||
      depth_valid.type() != CV_8U || depth_gradient.size() != curvature.size() ||
      depth_valid.size() != curvature.size() || curvature.empty()) {
    throw std::invalid_argument(
        "seeds: depth gradient, curvature (CV_32F) and validity (CV_8U) must share one size");
  }
  std::string error;
  if (!params.IsValid(&error)) throw std::invalid_argument(error);
}

// The boundary map of 3.3: Kittler-Illingworth thresholds (with floors) on the relative depth
// gradient and on the negative curvature (eq. 3.32), combined; specks dropped. Sets r->boundary
// and the thresholds.
void BoundaryMap(const cv::Mat& depth_gradient, const cv::Mat& curvature,
                 const cv::Mat& depth_valid, const SegmentParams& params, SeedResult* r) {
  const cv::Size size = curvature.size();
  cv::Mat neg = cv::max(-curvature, 0.0);
  cv::Mat neg_mask = (neg > 0) & depth_valid;
  r->depth_gradient_threshold =
      std::max(KittlerIllingworthThreshold(depth_gradient, depth_valid), params.min_depth_gradient);
  r->curvature_threshold =
      std::max(KittlerIllingworthThreshold(neg, neg_mask), params.min_neg_curvature);
  r->boundary = (depth_gradient > r->depth_gradient_threshold) | (neg > r->curvature_threshold);
  if (params.min_boundary_px > 0) {  // drop specks of depth noise
    cv::Mat cc, st, ce;
    const int nb = cv::connectedComponentsWithStats(r->boundary, cc, st, ce, 8, CV_32S);
    std::vector<std::uint8_t> small(static_cast<std::size_t>(nb), 0);
    for (int c = 1; c < nb; ++c) {
      small[static_cast<std::size_t>(c)] = st.at<int>(c, cv::CC_STAT_AREA) < params.min_boundary_px;
    }
    for (int y = 0; y < size.height; ++y) {
      const int* l = cc.ptr<int>(y);
      std::uint8_t* b = r->boundary.ptr<std::uint8_t>(y);
      for (int x = 0; x < size.width; ++x) {
        if (small[static_cast<std::size_t>(l[x])]) b[x] = 0;
      }
    }
  }
}

cv::Mat Dilated(const cv::Mat& mask, double radius_px) {
  if (radius_px <= 0) return mask.clone();
  const int k = 2 * static_cast<int>(std::ceil(radius_px)) + 1;
  cv::Mat out;
  cv::dilate(mask, out, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(k, k)));
  return out;
}

// The pixels of `mask` (CV_8U) 8-connected to a pixel of `seed` (CV_8U, a subset of mask).
cv::Mat ConnectedTo(const cv::Mat& mask, const cv::Mat& seed) {
  cv::Mat cc;
  const int nc = cv::connectedComponents(mask, cc, 8, CV_32S);
  std::vector<std::uint8_t> touch(static_cast<std::size_t>(nc), 0);
  for (int y = 0; y < mask.rows; ++y) {
    const int* c = cc.ptr<int>(y);
    const std::uint8_t* s = seed.ptr<std::uint8_t>(y);
    for (int x = 0; x < mask.cols; ++x) {
      if (s[x]) touch[static_cast<std::size_t>(c[x])] = 1;
    }
  }
  touch[0] = 0;
  cv::Mat out(mask.size(), CV_8U, cv::Scalar(0));
  for (int y = 0; y < mask.rows; ++y) {
    const int* c = cc.ptr<int>(y);
    std::uint8_t* o = out.ptr<std::uint8_t>(y);
    for (int x = 0; x < mask.cols; ++x) o[x] = touch[static_cast<std::size_t>(c[x])] ? 255 : 0;
  }
  return out;
}

// Regions (CV_32S labels 1..n-1, 0 = none) between min_seed_px and max_seed_fraction become
// seeds 1..N, eroded by seed_erode_px; background = farther than band_px from every seed, plus
// `extra_background` (optional CV_8U) where no seed is; seeds emptied by the erosion dropped.
void FinishSeeds(const cv::Mat& labels, int n, const cv::Mat& extra_background,
                 const SegmentParams& params, SeedResult* r) {
  const cv::Size size = labels.size();
  std::vector<int> area_of(static_cast<std::size_t>(std::max(n, 1)), 0);
  for (int y = 0; y < size.height; ++y) {
    const int* l = labels.ptr<int>(y);
    for (int x = 0; x < size.width; ++x) ++area_of[static_cast<std::size_t>(l[x])];
  }
  const double max_area = params.max_seed_fraction * static_cast<double>(size.area());
  std::vector<int> new_id(static_cast<std::size_t>(std::max(n, 1)), 0);
  int next = 0;
  for (int c = 1; c < n; ++c) {
    const int area = area_of[static_cast<std::size_t>(c)];
    if (area >= params.min_seed_px && area <= max_area)
      new_id[static_cast<std::size_t>(c)] = ++next;
  }
  cv::Mat seed_mask(size, CV_8U, cv::Scalar(0));
  r->seeds = cv::Mat(size, CV_16U, cv::Scalar(0));
  for (int y = 0; y < size.height; ++y) {
    const int* l = labels.ptr<int>(y);
    std::uint16_t* s = r->seeds.ptr<std::uint16_t>(y);
    std::uint8_t* m = seed_mask.ptr<std::uint8_t>(y);
    for (int x = 0; x < size.width; ++x) {
      const int id = new_id[static_cast<std::size_t>(l[x])];
      s[x] = static_cast<std::uint16_t>(id);
      m[x] = id ? 255 : 0;
    }
  }
  if (params.seed_erode_px > 0) {
    const int k = 2 * static_cast<int>(std::ceil(params.seed_erode_px)) + 1;
    cv::Mat eroded;
    cv::erode(seed_mask, eroded, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(k, k)));
    r->seeds.setTo(0, eroded == 0);
  }
  // Background: outside every seed's dilated contour (distance to the nearest seed > band).
  cv::Mat dist;
  cv::distanceTransform(seed_mask == 0, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  r->seeds.setTo(kBackgroundSeed, dist > params.band_px);
  if (!extra_background.empty()) {
    r->seeds.setTo(kBackgroundSeed, extra_background & (r->seeds == 0) & (seed_mask == 0));
  }
  // Seeds that vanished in the erosion are dropped; renumber 1..N.
  std::vector<int> count(static_cast<std::size_t>(next + 1), 0);
  for (int y = 0; y < size.height; ++y) {
    const std::uint16_t* s = r->seeds.ptr<std::uint16_t>(y);
    for (int x = 0; x < size.width; ++x) {
      if (s[x] != 0 && s[x] != kBackgroundSeed) ++count[s[x]];
    }
  }
  std::vector<std::uint16_t> remap(static_cast<std::size_t>(next + 1), 0);
  int final_id = 0;
  for (int c = 1; c <= next; ++c) {
    if (count[static_cast<std::size_t>(c)] > 0)
      remap[static_cast<std::size_t>(c)] = static_cast<std::uint16_t>(++final_id);
  }
  for (int y = 0; y < size.height; ++y) {
    std::uint16_t* s = r->seeds.ptr<std::uint16_t>(y);
    for (int x = 0; x < size.width; ++x) {
      if (s[x] != 0 && s[x] != kBackgroundSeed) s[x] = remap[s[x]];
    }
  }
  r->objects = final_id;
}

// Plane n . p + d = 0 through three points (unit n); false when they are (nearly) collinear.
bool PlaneThrough(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                  Eigen::Vector4d* plane) {
  Eigen::Vector3d n = (b - a).cross(c - a);
  const double len = n.norm();
  if (!(len > 1e-12)) return false;
  n /= len;
  *plane << n, -n.dot(a);
  return true;
}

// Least-squares plane of points (smallest eigenvector of their covariance).
Eigen::Vector4d FitPlaneLsq(const std::vector<Eigen::Vector3d>& pts) {
  Eigen::Vector3d mean;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(segment_detail::Scatter(pts, &mean));
  const Eigen::Vector3d n = es.eigenvectors().col(0);
  Eigen::Vector4d plane;
  plane << n, -n.dot(mean);
  return plane;
}

// MSAC (Torr and Zisserman 2000) on points with per-point inlier thresholds thr_m[i] (the cost of
// a point is min(r^2, thr^2) / thr^2), then two least-squares refits on the inliers. The normal
// is turned toward the camera (d > 0). False when there are fewer than 3 points.
bool FitPlaneMsac(const std::vector<Eigen::Vector3d>& pts, const std::vector<double>& thr_m,
                  int iterations, std::uint32_t seed, Eigen::Vector4d* plane) {
  const std::size_t n = pts.size();
  if (n < 3) return false;
  std::mt19937 rng(seed);
  std::uniform_int_distribution<std::size_t> pick(0, n - 1);
  double best_cost = std::numeric_limits<double>::infinity();
  Eigen::Vector4d best = Eigen::Vector4d::Zero();
  bool found = false;
  for (int it = 0; it < iterations; ++it) {
    Eigen::Vector4d h;
    if (!PlaneThrough(pts[pick(rng)], pts[pick(rng)], pts[pick(rng)], &h)) continue;
    double cost = 0;
    for (std::size_t i = 0; i < n && cost < best_cost; ++i) {
      const double r = (h.head<3>().dot(pts[i]) + h[3]) / thr_m[i];
      cost += std::min(r * r, 1.0);
    }
    if (cost < best_cost) {
      best_cost = cost;
      best = h;
      found = true;
    }
  }
  if (!found) return false;
  for (int refit = 0; refit < 2; ++refit) {
    std::vector<Eigen::Vector3d> in;
    for (std::size_t i = 0; i < n; ++i) {
      if (std::abs(best.head<3>().dot(pts[i]) + best[3]) < thr_m[i]) in.push_back(pts[i]);
    }
    if (in.size() < 3) break;
    best = FitPlaneLsq(in);
  }
  if (best[3] < 0) best = -best;
  *plane = best;
  return true;
}

// Leaf cores of a region (CV_8U mask, in the component's box) under the distance transform D:
// the region is eroded level by level (D > level); when it falls into two or more significant
// pieces (area >= min_core_px and a maximum of D >= neck_ratio * level, i.e. fat pieces joined by
// a neck), each piece is split further; a region that never splits is one core.
void LeafCores(const cv::Mat& region, const cv::Mat& D, float level, double neck_ratio,
               int min_core_px, std::vector<cv::Mat>* out) {
  cv::Mat current = region;
  double max_d = 0;
  cv::minMaxLoc(D, nullptr, &max_d, nullptr, nullptr, region);
  // A significant piece at level r needs a maximum >= neck_ratio * r, so r <= max_d / neck_ratio.
  for (float r = level + 1.0f; r * neck_ratio <= max_d; r += 1.0f) {
    cv::Mat cc, st, ce;
    const cv::Mat above = current & (D > r);
    const int nc = cv::connectedComponentsWithStats(above, cc, st, ce, 8, CV_32S);
    std::vector<float> piece_max(static_cast<std::size_t>(nc), 0.0f);
    for (int y = 0; y < cc.rows; ++y) {
      const int* l = cc.ptr<int>(y);
      const float* d = D.ptr<float>(y);
      for (int x = 0; x < cc.cols; ++x) {
        if (l[x])
          piece_max[static_cast<std::size_t>(l[x])] =
              std::max(piece_max[static_cast<std::size_t>(l[x])], d[x]);
      }
    }
    std::vector<int> pieces;
    for (int c = 1; c < nc; ++c) {
      if (st.at<int>(c, cv::CC_STAT_AREA) >= min_core_px &&
          piece_max[static_cast<std::size_t>(c)] >= neck_ratio * r) {
        pieces.push_back(c);
      }
    }
    if (pieces.empty()) break;
    if (pieces.size() >= 2) {
      for (const int c : pieces) LeafCores(cc == c, D, r, neck_ratio, min_core_px, out);
      return;
    }
    current = cv::Mat(cc == pieces[0]);  // a new buffer: `current` may share `region`'s
  }
  out->push_back(region);
}

// Connected regions of `inside` (4-connected), each split at its necks (LeafCores) with the
// pixels given to the geodesically nearest core and a one-pixel gap where two cores meet.
// CV_32S labels 1..*n-1.
cv::Mat SplitAtNecks(const cv::Mat& inside, const SegmentParams& params, int* n) {
  constexpr double kConvexSolidity = 0.95;  // area / convex-hull area of a region without a neck
  cv::Mat cc, st, ce;
  const int nc = cv::connectedComponentsWithStats(inside, cc, st, ce, 4, CV_32S);
  cv::Mat labels(inside.size(), CV_32S, cv::Scalar(0));
  int next = 1;
  if (params.plane_neck_ratio <= 0) {
    *n = nc;
    return cc;
  }
  cv::Mat D;
  cv::distanceTransform(inside, D, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  const int min_core = std::max(1, params.plane_neck_min_core_px);
  for (int c = 1; c < nc; ++c) {
    const cv::Rect box(st.at<int>(c, cv::CC_STAT_LEFT), st.at<int>(c, cv::CC_STAT_TOP),
                       st.at<int>(c, cv::CC_STAT_WIDTH), st.at<int>(c, cv::CC_STAT_HEIGHT));
    const cv::Mat comp = cc(box) == c;
    cv::Mat lab = labels(box);
    if (st.at<int>(c, cv::CC_STAT_AREA) < params.min_seed_px) {
      lab.setTo(next++, comp);
      continue;
    }
    // A convex region has no neck: skip the level search when the region fills its hull.
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(comp.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
    std::vector<cv::Point> all_pts;
    for (const auto& c : contours) all_pts.insert(all_pts.end(), c.begin(), c.end());
    std::vector<cv::Point> hull;
    if (!all_pts.empty()) cv::convexHull(all_pts, hull);
    const double hull_area = hull.size() >= 3 ? cv::contourArea(hull) : 0.0;
    if (hull_area > 0 && st.at<int>(c, cv::CC_STAT_AREA) >= kConvexSolidity * hull_area) {
      lab.setTo(next++, comp);
      continue;
    }
    std::vector<cv::Mat> cores;
    LeafCores(comp, D(box), 0.0f, params.plane_neck_ratio, min_core, &cores);
    if (cores.size() < 2) {
      lab.setTo(next++, comp);
      continue;
    }
    // Multi-source breadth-first growth of the cores inside the component (4-connected).
    cv::Mat owner(box.size(), CV_32S, cv::Scalar(0));
    std::vector<cv::Point> frontier;
    for (std::size_t k = 0; k < cores.size(); ++k) {
      owner.setTo(static_cast<int>(k + 1), cores[k]);
    }
    for (int y = 0; y < box.height; ++y) {
      for (int x = 0; x < box.width; ++x) {
        if (owner.at<int>(y, x)) frontier.emplace_back(x, y);
      }
    }
    const cv::Point dirs[4] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
    while (!frontier.empty()) {
      std::vector<cv::Point> next_frontier;
      for (const cv::Point& p : frontier) {
        for (const cv::Point& d : dirs) {
          const cv::Point q = p + d;
          if (q.x < 0 || q.y < 0 || q.x >= box.width || q.y >= box.height) continue;
          if (!comp.at<std::uint8_t>(q) || owner.at<int>(q)) continue;
          owner.at<int>(q) = owner.at<int>(p);
          next_frontier.push_back(q);
        }
      }
      frontier.swap(next_frontier);
    }
    // A gap between cores: pixels with a 4-neighbour of another core leave the seeds.
    cv::Mat gap(box.size(), CV_8U, cv::Scalar(0));
    for (int y = 0; y < box.height; ++y) {
      for (int x = 0; x < box.width; ++x) {
        const int o = owner.at<int>(y, x);
        if (!o) continue;
        for (const cv::Point& d : dirs) {
          const cv::Point q(x + d.x, y + d.y);
          if (q.x < 0 || q.y < 0 || q.x >= box.width || q.y >= box.height) continue;
          const int oq = owner.at<int>(q);
          if (oq && oq != o) gap.at<std::uint8_t>(y, x) = 255;
        }
      }
    }
    for (std::size_t k = 0; k < cores.size(); ++k) {
      lab.setTo(next++, (owner == static_cast<int>(k + 1)) & (gap == 0));
    }
  }
  *n = next;
  return labels;
}

// Seeds joined along `into` (into[A] = B: A joins B; 0 = stays; chains followed to their end,
// at most n hops, so a cycle cannot hang): every seed takes its chain's last seed's label, and
// the labels are renumbered 1..N in order of first appearance.
void JoinSeedsInto(const std::vector<int>& into, SeedResult* r) {
  const int n = r->objects;
  std::vector<std::uint16_t> remap(static_cast<std::size_t>(n + 1), 0);
  int next = 0;
  auto root = [&](int id) {
    for (int hops = 0; into[static_cast<std::size_t>(id)] && hops <= n; ++hops)
      id = into[static_cast<std::size_t>(id)];
    return id;
  };
  for (int id = 1; id <= n; ++id) {
    const int top = root(id);
    if (!remap[static_cast<std::size_t>(top)])
      remap[static_cast<std::size_t>(top)] = static_cast<std::uint16_t>(++next);
    remap[static_cast<std::size_t>(id)] = remap[static_cast<std::size_t>(top)];
  }
  for (int y = 0; y < r->seeds.rows; ++y) {
    std::uint16_t* s = r->seeds.ptr<std::uint16_t>(y);
    for (int x = 0; x < r->seeds.cols; ++x) {
      if (s[x] != 0 && s[x] != kBackgroundSeed) s[x] = remap[s[x]];
    }
  }
  r->objects = next;
}

// Seeds that are parts of one object (a mug's inside and outside, a can's top and side, split
// at a convex rim) are merged: for two seeds, the zone within `gap_px` of both is examined. They
// are one object when fewer than `max_fraction` of its pixels are a depth edge (relative gradient
// above the seeds' threshold) or a concave crease (negative curvature beyond the seeds'
// threshold): nothing separates them ("open"). Or when the zone is a convex rim: its mean signed
// curvature exceeds `rim_min_curvature` (the near surface bends over the edge; between two objects
// the zone is flat or concave, and curvature is 0 across an occlusion), fewer than `max_fraction`
// of it are concave creases and fewer than `rim_max_fraction` are depth edges (the far side of a
// rim is a depth step). rim_max_fraction <= max_fraction turns the rim rule off.
// The bend of a pair is the larger of the two seeds' mean curvature over their pixels within
// 2 gap_px of the other; a pair whose bend is not above `min_bend` does not merge (neither side
// bends over toward the other: one box resting on another meets it in a concave crease).
// Order and conflicts: two seeds whose zone is at least max(`rim_max_fraction`, `max_fraction`)
// concave crease are apart (a cannot-link: two objects pressed together), and no merge joins
// two groups holding such a pair. Rims with a clear bend (above `rim_min_bend`: a mug's outside
// bending over its rim) merge first, then the rest by increasing edge-or-crease fraction. So the
// insides of two touching mugs, whose rims meet in a smooth convex band (open, little bend), stay
// apart once each has joined its own outside and the outsides are pressed together in a crease.
// Renumbers 1..N.
void MergeJoinedSeeds(const cv::Mat& depth_gradient, const cv::Mat& curvature, double gap_px,
                      double max_fraction, double rim_max_fraction, double rim_min_curvature,
                      double rim_min_bend, double min_bend, SeedResult* r) {
  const int n = r->objects;
  if (n < 2 || max_fraction <= 0) return;
  const cv::Rect all(0, 0, r->seeds.cols, r->seeds.rows);
  const int g = static_cast<int>(std::ceil(gap_px));
  const cv::Mat kernel =
      cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * g + 1, 2 * g + 1));
  const cv::Mat near_kernel =
      cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(4 * g + 1, 4 * g + 1));
  std::vector<cv::Rect> box(static_cast<std::size_t>(n + 1));
  std::vector<cv::Mat> seed(static_cast<std::size_t>(n + 1));   // seed mask, on box
  std::vector<cv::Mat> grown(static_cast<std::size_t>(n + 1));  // dilated by gap_px, on box
  std::vector<cv::Mat> near(static_cast<std::size_t>(n + 1));   // dilated by 2 gap_px, on box
  for (int id = 1; id <= n; ++id) {
    const auto i = static_cast<std::size_t>(id);
    const cv::Rect b = cv::boundingRect(r->seeds == id);
    box[i] = cv::Rect(b.x - 2 * g, b.y - 2 * g, b.width + 4 * g, b.height + 4 * g) & all;
    seed[i] = r->seeds(box[i]) == id;
    cv::dilate(seed[i], grown[i], kernel);
    cv::dilate(seed[i], near[i], near_kernel);
  }
  struct Merge {
    int a, b;
    bool bend;
    double fraction;
  };
  std::vector<Merge> merges;
  std::vector<std::pair<int, int>> apart;
  for (int a = 1; a <= n; ++a) {
    for (int b = a + 1; b <= n; ++b) {
      const auto ia = static_cast<std::size_t>(a), ib = static_cast<std::size_t>(b);
      const cv::Rect both = box[ia] & box[ib];
      if (both.area() == 0) continue;
      const cv::Mat zone = grown[ia](both - box[ia].tl()) & grown[ib](both - box[ib].tl());
      const int zone_px = cv::countNonZero(zone);
      if (zone_px < 2 * g) continue;  // they do not face each other
      const cv::Mat edge = (depth_gradient(both) > r->depth_gradient_threshold) & zone;
      const cv::Mat crease = (curvature(both) < -r->curvature_threshold) & zone;
      const int crease_px = cv::countNonZero(crease);
      const double fraction = cv::countNonZero(edge | crease) / static_cast<double>(zone_px);
      if (crease_px >= std::max(rim_max_fraction, max_fraction) * zone_px) {
        apart.emplace_back(a, b);
        continue;
      }
      const bool open = fraction < max_fraction;
      const bool rim = rim_max_fraction > max_fraction && crease_px < max_fraction * zone_px &&
                       cv::countNonZero(edge) < rim_max_fraction * zone_px &&
                       cv::mean(curvature(both), zone)[0] > rim_min_curvature;
      if (!open && !rim) continue;
      // The bend: mean curvature of each seed's pixels near the other, the larger.
      const cv::Mat a_near_b = seed[ia](both - box[ia].tl()) & near[ib](both - box[ib].tl());
      const cv::Mat b_near_a = seed[ib](both - box[ib].tl()) & near[ia](both - box[ia].tl());
      double bend = -std::numeric_limits<double>::infinity();
      if (cv::countNonZero(a_near_b)) bend = std::max(bend, cv::mean(curvature(both), a_near_b)[0]);
      if (cv::countNonZero(b_near_a)) bend = std::max(bend, cv::mean(curvature(both), b_near_a)[0]);
      if (!(bend > min_bend)) continue;
      merges.push_back({a, b, rim && bend > rim_min_bend, fraction});
    }
  }
  std::stable_sort(merges.begin(), merges.end(), [](const Merge& x, const Merge& y) {
    if (x.bend != y.bend) return x.bend;
    return x.fraction < y.fraction;
  });
  std::vector<int> parent(static_cast<std::size_t>(n + 1));
  for (int i = 0; i <= n; ++i) parent[static_cast<std::size_t>(i)] = i;
  auto find = [&](int i) {
    while (parent[static_cast<std::size_t>(i)] != i) i = parent[static_cast<std::size_t>(i)];
    return i;
  };
  for (const Merge& m : merges) {
    const int ra = find(m.a), rb = find(m.b);
    if (ra == rb) continue;
    bool conflict = false;
    for (const auto& [u, v] : apart) {
      const int fu = find(u), fv = find(v);
      if ((fu == ra && fv == rb) || (fu == rb && fv == ra)) conflict = true;
    }
    if (!conflict) parent[static_cast<std::size_t>(rb)] = ra;
  }
  std::vector<int> into(static_cast<std::size_t>(n + 1), 0);
  for (int id = 1; id <= n; ++id) {
    const int root = find(id);
    if (root != id) into[static_cast<std::size_t>(id)] = root;
  }
  JoinSeedsInto(into, r);
}

// Median of the finite values of `values` (CV_32F) where `mask` (CV_8U, same size) is set; NaN
// when there are none.
float MaskedMedian(const cv::Mat& values, const cv::Mat& mask) {
  std::vector<float> v;
  for (int y = 0; y < values.rows; ++y) {
    const float* p = values.ptr<float>(y);
    const std::uint8_t* m = mask.ptr<std::uint8_t>(y);
    for (int x = 0; x < values.cols; ++x) {
      if (m[x] && std::isfinite(p[x])) v.push_back(p[x]);
    }
  }
  if (v.empty()) return std::numeric_limits<float>::quiet_NaN();
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// A seed A lying wholly inside another seed B once B is dilated by `gap_px` and its holes are
// filled (B surrounds A up to the gaps the split leaves) and lower than its surroundings (median
// height above the dominant plane below the median of B's pixels within 2 gap_px of A) is a floor
// seen through an opening of B: a mug's inside bottom, whose concave crease to the inner wall
// kept it apart (MergeJoinedSeeds). It joins B. An object resting inside another and standing
// above its surroundings (an apple in a bowl) stays. Renumbers 1..N.
void MergeEnclosedSeeds(const cv::Mat& height_m, double gap_px, SeedResult* r) {
  const int n = r->objects;
  if (n < 2) return;
  const cv::Rect all(0, 0, r->seeds.cols, r->seeds.rows);
  const int g = static_cast<int>(std::ceil(gap_px));
  const cv::Mat kernel =
      cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * g + 1, 2 * g + 1));
  const cv::Mat near_kernel =
      cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(4 * g + 1, 4 * g + 1));
  std::vector<cv::Rect> seed_box(static_cast<std::size_t>(n + 1));
  for (int id = 1; id <= n; ++id)
    seed_box[static_cast<std::size_t>(id)] = cv::boundingRect(r->seeds == id);
  std::vector<int> into(static_cast<std::size_t>(n + 1), 0);  // A -> B
  for (int b = 1; b <= n; ++b) {
    const cv::Rect sb = seed_box[static_cast<std::size_t>(b)];
    // B dilated on its box padded by g + 1, holes filled: flood the outside from the padding.
    const cv::Rect box =
        cv::Rect(sb.x - g - 1, sb.y - g - 1, sb.width + 2 * g + 2, sb.height + 2 * g + 2) & all;
    cv::Mat grown;
    cv::dilate(r->seeds(box) == b, grown, kernel);
    cv::Mat outside;
    cv::copyMakeBorder(grown, outside, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
    cv::floodFill(outside, cv::Point(0, 0), cv::Scalar(128));
    const cv::Mat filled = outside(cv::Rect(1, 1, box.width, box.height)) != 128;
    for (int a = 1; a <= n; ++a) {
      const cv::Rect sa = seed_box[static_cast<std::size_t>(a)];
      if (a == b || into[static_cast<std::size_t>(a)] || (sa & box) != sa) continue;
      const cv::Mat seed_a = r->seeds(sa) == a;
      if (cv::countNonZero(seed_a & ~filled(sa - box.tl())) > 0) continue;
      // Heights of A and of B around it.
      const cv::Rect around =
          cv::Rect(sa.x - 2 * g, sa.y - 2 * g, sa.width + 4 * g, sa.height + 4 * g) & all;
      cv::Mat near_a;
      cv::dilate(r->seeds(around) == a, near_a, near_kernel);
      const float h_a = MaskedMedian(height_m(sa), seed_a);
      const float h_b = MaskedMedian(height_m(around), near_a & (r->seeds(around) == b));
      if (h_a < h_b) into[static_cast<std::size_t>(a)] = b;
    }
  }
  JoinSeedsInto(into, r);
}

// A seed A whose lowest pixels (the 5th percentile of its height above the dominant plane) stand
// more than `min_float_m` above the plane rests on nothing seen in the image. When its ring (the
// pixels between gap_px and 3 gap_px from it) is at least `min_ring_fraction` candidates (above
// the support), the seed B holding most of the ring holds at least `min_share` of it, A is
// nearer the camera than B's ring pixels (median depth) and rises less than `max_rise_m` above
// them (median height), A is a part of B in front of it: a mug's handle before its body, split
// off by the occlusion edge around it. It joins B. A box resting on another has the table behind
// its upper outline (its ring is not candidates); an apple standing in a bowl rises above it.
// Renumbers 1..N.
void MergeFrontedSeeds(const cv::Mat& height_m, const cv::Mat& depth_m, const cv::Mat& candidates,
                       double gap_px, double min_float_m, double min_ring_fraction,
                       double min_share, double max_rise_m, SeedResult* r) {
  const int n = r->objects;
  if (n < 2 || min_float_m <= 0) return;
  const cv::Rect all(0, 0, r->seeds.cols, r->seeds.rows);
  const int g = static_cast<int>(std::ceil(gap_px));
  const cv::Mat inner_kernel =
      cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * g + 1, 2 * g + 1));
  const cv::Mat outer_kernel =
      cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(6 * g + 1, 6 * g + 1));
  std::vector<int> into(static_cast<std::size_t>(n + 1), 0);  // A -> B
  for (int a = 1; a <= n; ++a) {
    const cv::Rect sa = cv::boundingRect(r->seeds == a);
    const cv::Rect box =
        cv::Rect(sa.x - 3 * g, sa.y - 3 * g, sa.width + 6 * g, sa.height + 6 * g) & all;
    const cv::Mat seed_a = r->seeds(box) == a;
    std::vector<float> h;
    for (int y = 0; y < box.height; ++y) {
      const std::uint8_t* m = seed_a.ptr<std::uint8_t>(y);
      const float* hp = height_m.ptr<float>(box.y + y) + box.x;
      for (int x = 0; x < box.width; ++x) {
        if (m[x] && std::isfinite(hp[x])) h.push_back(hp[x]);
      }
    }
    if (h.size() < 20) continue;
    const auto low = h.begin() + static_cast<std::ptrdiff_t>(h.size() / 20);
    std::nth_element(h.begin(), low, h.end());
    const double h_low = *low;
    cv::Mat inner, outer;
    cv::dilate(seed_a, inner, inner_kernel);
    cv::dilate(seed_a, outer, outer_kernel);
    const cv::Mat ring = outer & ~inner;
    const int ring_px = cv::countNonZero(ring);
    if (!ring_px) continue;
    const double cand_fraction =
        cv::countNonZero(ring & candidates(box)) / static_cast<double>(ring_px);
    std::vector<int> count(static_cast<std::size_t>(n + 1), 0);
    for (int y = 0; y < box.height; ++y) {
      const std::uint8_t* m = ring.ptr<std::uint8_t>(y);
      const std::uint16_t* s = r->seeds.ptr<std::uint16_t>(box.y + y) + box.x;
      for (int x = 0; x < box.width; ++x) {
        if (m[x] && s[x] != 0 && s[x] != kBackgroundSeed) ++count[s[x]];
      }
    }
    int b = 0;
    for (int k = 1; k <= n; ++k) {
      if (k != a && (!b || count[static_cast<std::size_t>(k)] > count[static_cast<std::size_t>(b)]))
        b = k;
    }
    const float z_a = MaskedMedian(depth_m(box), seed_a);
    const float z_b = MaskedMedian(depth_m(box), ring & (r->seeds(box) == b));
    const float hm_a = MaskedMedian(height_m(box), seed_a);
    const float hm_b = MaskedMedian(height_m(box), ring & (r->seeds(box) == b));
    if (h_low > min_float_m && cand_fraction >= min_ring_fraction &&
        count[static_cast<std::size_t>(b)] >= min_share * ring_px && z_a < z_b &&
        hm_a < hm_b + max_rise_m && into[static_cast<std::size_t>(b)] != a)
      into[static_cast<std::size_t>(a)] = b;
  }
  JoinSeedsInto(into, r);
}

// Seeds holding two box tops (beyond the thesis: two objects of different heights pressed
// together, whose common face shows no edge or crease, share one seed). Each seed is seen from
// above: its points projected on the dominant plane (n . p + d = 0) onto a grid of `cell_m`
// cells; the elevation of a cell is the largest height above the plane of the seed's points in
// it (a vertical face adds its top edge's height to the cells of its foot), median-filtered over
// the observed cells of its 3 x 3 neighbourhood (flying pixels at an occluding edge). A cell is
// flat when every observed cell of its 3 x 3 neighbourhood is within flat = 0.4 min_step_m of it;
// 4-connected flat cells form a plateau; its core is what a 3 x 3 erosion leaves (strips along a
// slope have none and are dropped). A plateau is exposed when at least a quarter of its
// 4-neighbour cells outside it are open: unobserved cells connected to the grid's border (the
// outside of the footprint) or cells lower than it by more than flat. A mug's floor, walled in
// by its sides, is not exposed. The exposed plateaus and the highest one are grouped by height
// (sorted, a rise of `min_step_m` or more starts a new group); a group whose cores cover less
// than `min_area_m2` is dropped. With two or more groups left, each group's region is its
// plateaus plus the observed cells within 2 cells of them and within flat of its height (its
// largest plateau's), and every seed pixel goes to the group whose region is nearest in the top
// view; pixels whose nearest two regions are within 2 cells of the same distance join neither
// (the cut decides them). A seed stays whole when a group would get fewer than `min_seed_px`
// pixels; the group with the most pixels keeps the id, the others get ids after r->objects.
// points_camera: CV_32FC3 (NaN = none); cell_m <= 0 = off.
void SplitSeedsAtPlateaus(const cv::Mat& points_camera, const Eigen::Vector4d& plane, double cell_m,
                          double min_area_m2, double min_step_m, int min_seed_px, SeedResult* r) {
  if (!(cell_m > 0) || r->objects < 1) return;
  constexpr int kMaxCells = 400;  // grid side cap (2 m at 5 mm)
  const Eigen::Vector3d n = plane.head<3>().normalized();
  const Eigen::Vector3d e_u = (std::abs(n.x()) < 0.9 ? n.cross(Eigen::Vector3d::UnitX())
                                                     : n.cross(Eigen::Vector3d::UnitY()))
                                  .normalized();
  const Eigen::Vector3d e_v = n.cross(e_u);
  const double flat_m = 0.4 * min_step_m;
  const double min_cells = min_area_m2 / (cell_m * cell_m);
  const int n_seeds = r->objects;
  int next_id = n_seeds;
  // Every seed's pixels with a point and their top-view coordinates, in one pass.
  struct Px {
    int x, y;
    double u, v, h;
  };
  std::vector<std::vector<Px>> pixels_of(static_cast<std::size_t>(n_seeds + 1));
  for (int y = 0; y < r->seeds.rows; ++y) {
    const std::uint16_t* s = r->seeds.ptr<std::uint16_t>(y);
    const cv::Vec3f* p = points_camera.ptr<cv::Vec3f>(y);
    for (int x = 0; x < r->seeds.cols; ++x) {
      if (s[x] == 0 || s[x] == kBackgroundSeed || !std::isfinite(p[x][2])) continue;
      const Eigen::Vector3d q(p[x][0], p[x][1], p[x][2]);
      pixels_of[s[x]].push_back({x, y, e_u.dot(q), e_v.dot(q), n.dot(q) + plane[3]});
    }
  }
  for (int id = 1; id <= n_seeds; ++id) {
    const std::vector<Px>& px = pixels_of[static_cast<std::size_t>(id)];
    if (static_cast<int>(px.size()) < 2 * min_seed_px) continue;
    double u0 = px[0].u, v0 = px[0].v, u1 = u0, v1 = v0;
    for (const Px& q : px) {
      u0 = std::min(u0, q.u), u1 = std::max(u1, q.u);
      v0 = std::min(v0, q.v), v1 = std::max(v1, q.v);
    }
    // One unobserved cell of margin on every side (the outside reaches the border).
    const int gw = static_cast<int>((u1 - u0) / cell_m) + 3;
    const int gh = static_cast<int>((v1 - v0) / cell_m) + 3;
    if (gw > kMaxCells || gh > kMaxCells) continue;
    auto cell_of = [&](const Px& q) {
      return cv::Point(static_cast<int>((q.u - u0) / cell_m) + 1,
                       static_cast<int>((q.v - v0) / cell_m) + 1);
    };
    const float kNone = -std::numeric_limits<float>::infinity();
    cv::Mat top(gh, gw, CV_32F, cv::Scalar(kNone));
    for (const Px& q : px) {
      float& t = top.at<float>(cell_of(q));
      t = std::max(t, static_cast<float>(q.h));
    }
    cv::Mat elev(gh, gw, CV_32F, cv::Scalar(kNone));
    cv::Mat observed(gh, gw, CV_8U, cv::Scalar(0));
    for (int y = 1; y < gh - 1; ++y) {
      for (int x = 1; x < gw - 1; ++x) {
        if (top.at<float>(y, x) == kNone) continue;
        float v[9];
        int k = 0;
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dx = -1; dx <= 1; ++dx) {
            const float t = top.at<float>(y + dy, x + dx);
            if (t != kNone) v[k++] = t;
          }
        }
        std::nth_element(v, v + k / 2, v + k);
        elev.at<float>(y, x) = v[k / 2];
        observed.at<std::uint8_t>(y, x) = 255;
      }
    }
    cv::Mat flat(gh, gw, CV_8U, cv::Scalar(0));
    for (int y = 1; y < gh - 1; ++y) {
      for (int x = 1; x < gw - 1; ++x) {
        const float e = elev.at<float>(y, x);
        if (e == kNone) continue;
        bool ok = true;
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dx = -1; dx <= 1; ++dx) {
            const float f = elev.at<float>(y + dy, x + dx);
            if (f != kNone && std::abs(f - e) > flat_m) ok = false;
          }
        }
        flat.at<std::uint8_t>(y, x) = ok ? 255 : 0;
      }
    }
    // The outside: unobserved cells 8-connected to the border.
    cv::Mat outside = ConnectedTo(observed == 0, [&] {
      cv::Mat border(gh, gw, CV_8U, cv::Scalar(0));
      cv::rectangle(border, cv::Rect(0, 0, gw, gh), cv::Scalar(255), 1);
      return border;
    }());
    cv::Mat cc, st, ce;
    const int nc = cv::connectedComponentsWithStats(flat, cc, st, ce, 4, CV_32S);
    struct Plateau {
      int label;
      float height_m;
      bool exposed;
      int core_cells;
    };
    std::vector<Plateau> plateaus;
    for (int c = 1; c < nc; ++c) {
      const cv::Mat in = cc == c;
      std::vector<float> hs;
      for (int y = 0; y < gh; ++y) {
        for (int x = 0; x < gw; ++x) {
          if (in.at<std::uint8_t>(y, x)) hs.push_back(elev.at<float>(y, x));
        }
      }
      std::nth_element(hs.begin(), hs.begin() + static_cast<std::ptrdiff_t>(hs.size() / 2),
                       hs.end());
      cv::Mat grown;
      cv::dilate(in, grown, cv::getStructuringElement(cv::MORPH_CROSS, cv::Size(3, 3)));
      const cv::Mat rim = grown & ~in;
      const int rim_cells = cv::countNonZero(rim);
      const float h_med = hs[hs.size() / 2];
      const cv::Mat open = outside | (observed & (elev < h_med - flat_m));
      const bool exposed = rim_cells > 0 && 4 * cv::countNonZero(rim & open) >= rim_cells;
      cv::Mat core;
      cv::erode(in, core, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3)),
                cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
      const int core_cells = cv::countNonZero(core);
      if (core_cells > 0) plateaus.push_back({c, h_med, exposed, core_cells});
    }
    if (plateaus.size() < 2) continue;
    std::sort(plateaus.begin(), plateaus.end(),
              [](const Plateau& a, const Plateau& b) { return a.height_m < b.height_m; });
    const float highest = plateaus.back().height_m;
    std::vector<int> group_of(static_cast<std::size_t>(nc), -1);
    int groups = 0;
    float last_h = 0;
    for (const Plateau& p : plateaus) {
      if (!p.exposed && p.height_m != highest) continue;
      if (groups == 0 || p.height_m - last_h >= min_step_m) ++groups;
      group_of[static_cast<std::size_t>(p.label)] = groups - 1;
      last_h = p.height_m;
    }
    // Groups covering less than min_area_m2 in all are no top: their plateaus join no group.
    std::vector<int> core_of(static_cast<std::size_t>(nc), 0);
    for (const Plateau& p : plateaus) core_of[static_cast<std::size_t>(p.label)] = p.core_cells;
    std::vector<int> group_cells(static_cast<std::size_t>(groups), 0);
    for (int c = 1; c < nc; ++c) {
      const int g = group_of[static_cast<std::size_t>(c)];
      if (g >= 0) group_cells[static_cast<std::size_t>(g)] += core_of[static_cast<std::size_t>(c)];
    }
    std::vector<int> renumber(static_cast<std::size_t>(groups), -1);
    int kept = 0;
    for (int g = 0; g < groups; ++g) {
      if (group_cells[static_cast<std::size_t>(g)] >= min_cells)
        renumber[static_cast<std::size_t>(g)] = kept++;
    }
    for (int& g : group_of) {
      if (g >= 0) g = renumber[static_cast<std::size_t>(g)];
    }
    groups = kept;
    if (groups < 2) continue;
    // Each group's region: its plateaus and the observed cells within 2 cells of them and within
    // 0.4 min_step_m of the group's height (its largest plateau's): the cells beside a step, not
    // flat themselves. The top-view distance (cells) of every cell to it.
    std::vector<float> group_h(static_cast<std::size_t>(groups), 0.0f);
    std::vector<int> group_best(static_cast<std::size_t>(groups), -1);
    for (const Plateau& p : plateaus) {
      const int g = group_of[static_cast<std::size_t>(p.label)];
      if (g >= 0 && p.core_cells > group_best[static_cast<std::size_t>(g)]) {
        group_best[static_cast<std::size_t>(g)] = p.core_cells;
        group_h[static_cast<std::size_t>(g)] = p.height_m;
      }
    }
    std::vector<cv::Mat> dist(static_cast<std::size_t>(groups));
    for (int g = 0; g < groups; ++g) {
      cv::Mat in_g(gh, gw, CV_8U, cv::Scalar(0));
      for (int y = 0; y < gh; ++y) {
        for (int x = 0; x < gw; ++x) {
          if (group_of[static_cast<std::size_t>(cc.at<int>(y, x))] == g)
            in_g.at<std::uint8_t>(y, x) = 255;
        }
      }
      const float hg = group_h[static_cast<std::size_t>(g)];
      cv::Mat reach;
      cv::dilate(in_g, reach, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5)));
      const cv::Mat region =
          in_g | (reach & observed & (elev > hg - flat_m) & (elev < hg + flat_m));
      cv::distanceTransform(region == 0, dist[static_cast<std::size_t>(g)], cv::DIST_L2,
                            cv::DIST_MASK_PRECISE);
    }
    std::vector<int> part(px.size(), -1);
    std::vector<int> part_px(static_cast<std::size_t>(groups), 0);
    for (std::size_t i = 0; i < px.size(); ++i) {
      const cv::Point c = cell_of(px[i]);
      int best = 0;
      float d_best = std::numeric_limits<float>::infinity(), d_second = d_best;
      for (int g = 0; g < groups; ++g) {
        const float d = dist[static_cast<std::size_t>(g)].at<float>(c);
        if (d < d_best) {
          d_second = d_best;
          d_best = d;
          best = g;
        } else if (d < d_second) {
          d_second = d;
        }
      }
      if (d_second - d_best < 2.0f) continue;
      part[i] = best;
      ++part_px[static_cast<std::size_t>(best)];
    }
    if (*std::min_element(part_px.begin(), part_px.end()) < min_seed_px) continue;
    // The group holding the most pixels keeps the id.
    const int keep =
        static_cast<int>(std::max_element(part_px.begin(), part_px.end()) - part_px.begin());
    std::vector<int> new_id(static_cast<std::size_t>(groups), 0);
    for (int g = 0; g < groups; ++g)
      new_id[static_cast<std::size_t>(g)] = g == keep ? id : ++next_id;
    for (std::size_t i = 0; i < px.size(); ++i) {
      r->seeds.at<std::uint16_t>(px[i].y, px[i].x) =
          static_cast<std::uint16_t>(part[i] < 0 ? 0 : new_id[static_cast<std::size_t>(part[i])]);
    }
  }
  r->objects = next_id;
}

// Holes of the split: a 4-connected component of unlabelled pixels (labels == 0, and regions of
// labels 1..n-1 smaller than min_seed_px, which would seed nothing) that lies inside the image,
// consists of candidates only (above the support) and borders exactly one region is cut out by
// boundary specks inside that region (depth noise on untextured or strongly textured faces, a
// dimple), not by an edge that separates anything: it joins the region. Holes reaching the table
// (a mug handle's opening) or bordering two regions stay (small regions among them become 0).
void FillEnclosedHoles(const cv::Mat& candidates, int n, int min_seed_px, cv::Mat* labels) {
  std::vector<int> area(static_cast<std::size_t>(std::max(n, 1)), 0);
  for (int y = 0; y < labels->rows; ++y) {
    const int* l = labels->ptr<int>(y);
    for (int x = 0; x < labels->cols; ++x) ++area[static_cast<std::size_t>(l[x])];
  }
  for (int y = 0; y < labels->rows; ++y) {
    int* l = labels->ptr<int>(y);
    for (int x = 0; x < labels->cols; ++x) {
      if (l[x] && area[static_cast<std::size_t>(l[x])] < min_seed_px) l[x] = 0;
    }
  }
  cv::Mat cc;
  const int nc = cv::connectedComponents(*labels == 0, cc, 4, CV_32S);
  constexpr int kNone = 0, kMany = -1;
  std::vector<int> owner(static_cast<std::size_t>(nc), kNone);
  std::vector<std::uint8_t> bad(static_cast<std::size_t>(nc), 0);
  const int w = labels->cols, h = labels->rows;
  for (int y = 0; y < h; ++y) {
    const int* c = cc.ptr<int>(y);
    const std::uint8_t* cand = candidates.ptr<std::uint8_t>(y);
    for (int x = 0; x < w; ++x) {
      const int k = c[x];
      if (!k) continue;
      const auto i = static_cast<std::size_t>(k);
      if (!cand[x] || x == 0 || y == 0 || x == w - 1 || y == h - 1) {
        bad[i] = 1;
        continue;
      }
      const int nb[4] = {labels->at<int>(y, x - 1), labels->at<int>(y, x + 1),
                         labels->at<int>(y - 1, x), labels->at<int>(y + 1, x)};
      for (const int l : nb) {
        if (!l) continue;
        if (owner[i] == kNone) {
          owner[i] = l;
        } else if (owner[i] != l) {
          owner[i] = kMany;
        }
      }
    }
  }
  for (int y = 0; y < h; ++y) {
    const int* c = cc.ptr<int>(y);
    int* l = labels->ptr<int>(y);
    for (int x = 0; x < w; ++x) {
      const auto i = static_cast<std::size_t>(c[x]);
      if (c[x] && !bad[i] && owner[i] > 0) l[x] = owner[i];
    }
  }
}

// Regions of `labels` (CV_32S 1..n-1) whose mean confidence is below `min_mean` are cleared (0):
// they become neither seed nor background. A non-finite confidence counts as 0.
void DropUnconfidentRegions(const cv::Mat& confidence, int n, double min_mean, cv::Mat* labels) {
  std::vector<double> sum(static_cast<std::size_t>(n), 0.0);
  std::vector<int> count(static_cast<std::size_t>(n), 0);
  for (int y = 0; y < labels->rows; ++y) {
    const int* l = labels->ptr<int>(y);
    const float* c = confidence.ptr<float>(y);
    for (int x = 0; x < labels->cols; ++x) {
      if (!l[x]) continue;
      sum[static_cast<std::size_t>(l[x])] += std::isfinite(c[x]) ? c[x] : 0.0;
      ++count[static_cast<std::size_t>(l[x])];
    }
  }
  std::vector<std::uint8_t> drop(static_cast<std::size_t>(n), 0);
  for (int k = 1; k < n; ++k) {
    const auto i = static_cast<std::size_t>(k);
    drop[i] = count[i] > 0 && sum[i] < min_mean * count[i];
  }
  for (int y = 0; y < labels->rows; ++y) {
    int* l = labels->ptr<int>(y);
    for (int x = 0; x < labels->cols; ++x) {
      if (drop[static_cast<std::size_t>(l[x])]) l[x] = 0;
    }
  }
}

}  // namespace

SeedResult DetectSeeds(const cv::Mat& depth_gradient, const cv::Mat& curvature,
                       const cv::Mat& depth_valid, const SegmentParams& params) {
  CheckSeedInputs(depth_gradient, curvature, depth_valid, params);
  SeedResult r;
  BoundaryMap(depth_gradient, curvature, depth_valid, params, &r);
  // Regions enclosed by the boundaries (and unknown depth), dilated, filtered by size.
  const cv::Mat closed = Dilated(r.boundary | (depth_valid == 0), params.boundary_dilate_px);
  cv::Mat labels;
  const int n = cv::connectedComponents(closed == 0, labels, 4, CV_32S);
  FinishSeeds(labels, n, cv::Mat(), params, &r);
  return r;
}

SeedResult DetectSeedsOnPlane(const cv::Mat& depth_m, const PinholeCamera& camera,
                              const cv::Mat& depth_gradient, const cv::Mat& curvature,
                              const cv::Mat& depth_valid, const SegmentParams& params,
                              const cv::Mat& confidence) {
  CheckSeedInputs(depth_gradient, curvature, depth_valid, params);
  if (depth_m.type() != CV_32F || depth_m.size() != curvature.size() ||
      camera.size() != curvature.size()) {
    throw std::invalid_argument("seeds: depth (CV_32F) and camera must have the features' size");
  }
  if (!confidence.empty() &&
      (confidence.type() != CV_32F || confidence.size() != curvature.size())) {
    throw std::invalid_argument(
        "seeds: confidence must be empty or CV_32F (0..1) of the features' size");
  }
  const cv::Size size = curvature.size();
  SeedResult r;
  BoundaryMap(depth_gradient, curvature, depth_valid, params, &r);
  const cv::Mat pts = DepthToPointsCamera(depth_m, camera);
  cv::Mat valid = depth_valid.clone();
  for (int y = 0; y < size.height; ++y) {
    const cv::Vec3f* p = pts.ptr<cv::Vec3f>(y);
    std::uint8_t* v = valid.ptr<std::uint8_t>(y);
    for (int x = 0; x < size.width; ++x) {
      if (!std::isfinite(p[x][2])) v[x] = 0;
    }
  }
  auto point = [&](int x, int y) {
    const cv::Vec3f p = pts.at<cv::Vec3f>(y, x);
    return Eigen::Vector3d(p[0], p[1], p[2]);
  };
  // Noise model: sigma(z) = s z^2 (z in metres); the MSAC threshold is plane_inlier_m z^2.
  const int step = params.plane_sample_step_px;
  // The points of `mask` on the sampling grid, with their MSAC thresholds.
  auto grid_sample = [&](const cv::Mat& mask, std::vector<Eigen::Vector3d>* pts_out,
                         std::vector<double>* thr_out) {
    for (int y = step / 2; y < size.height; y += step) {
      for (int x = step / 2; x < size.width; x += step) {
        if (!mask.at<std::uint8_t>(y, x)) continue;
        const Eigen::Vector3d p = point(x, y);
        pts_out->push_back(p);
        thr_out->push_back(params.plane_inlier_m * p.z() * p.z());
      }
    }
  };
  std::vector<Eigen::Vector3d> sample;
  std::vector<double> thr;
  grid_sample(valid, &sample, &thr);
  Eigen::Vector4d dominant;
  if (!FitPlaneMsac(sample, thr, params.plane_iterations, 0x5eed5u, &dominant)) {
    r.candidates = cv::Mat(size, CV_8U, cv::Scalar(0));
    FinishSeeds(cv::Mat(size, CV_32S, cv::Scalar(0)), 1, cv::Mat(), params, &r);
    return r;
  }
  r.planes_camera.push_back(dominant);
  // Robust height noise at 1 m: 1.4826 MAD of (residual / z^2) over the inliers.
  std::vector<double> scaled;
  for (std::size_t i = 0; i < sample.size(); ++i) {
    const double res = dominant.head<3>().dot(sample[i]) + dominant[3];
    if (std::abs(res) < thr[i]) scaled.push_back(std::abs(res) / (sample[i].z() * sample[i].z()));
  }
  double sigma_1m = params.plane_inlier_m / 3.0;
  if (scaled.size() > 10) {
    std::nth_element(scaled.begin(),
                     scaled.begin() + static_cast<std::ptrdiff_t>(scaled.size() / 2), scaled.end());
    sigma_1m = 1.4826 * scaled[scaled.size() / 2];
  }
  r.plane_sigma_1m_m = sigma_1m;
  auto margin = [&](double z) {
    return std::max(params.plane_min_height_m, params.plane_height_sigmas * sigma_1m * z * z);
  };
  // Candidates above the dominant plane; support = its inliers.
  cv::Mat candidates(size, CV_8U, cv::Scalar(0)), support(size, CV_8U, cv::Scalar(0));
  cv::Mat height_m(size, CV_32F, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  for (int y = 0; y < size.height; ++y) {
    for (int x = 0; x < size.width; ++x) {
      if (!valid.at<std::uint8_t>(y, x)) continue;
      const Eigen::Vector3d p = point(x, y);
      const double h = dominant.head<3>().dot(p) + dominant[3];
      height_m.at<float>(y, x) = static_cast<float>(h);
      const double m = margin(p.z());
      if (h > m && h < params.plane_max_height_m) candidates.at<std::uint8_t>(y, x) = 255;
      if (std::abs(h) <= m) support.at<std::uint8_t>(y, x) = 255;
    }
  }
  // Further support planes among the candidates (a board on the table): kept when their
  // largest connected inlier region is large; that region leaves the candidates.
  const double min_area_m2 = params.plane_support_min_area_m2;
  // Surface a pixel covers on a plane: z^3 / (fx fy |n . p|) (grazing views capped at 1/0.1).
  auto footprint_m2 = [&](const Eigen::Vector3d& p, const Eigen::Vector4d& plane) {
    const double np = std::max(std::abs(plane.head<3>().dot(p)), 0.1 * p.norm());
    return p.z() * p.z() * p.z() / (camera.fx * camera.fy * np);
  };
  for (int k = 1; k < params.plane_max_planes && min_area_m2 > 0; ++k) {
    std::vector<Eigen::Vector3d> cs;
    std::vector<double> ct;
    grid_sample(candidates, &cs, &ct);
    if (cs.size() < 50) break;
    Eigen::Vector4d plane;
    if (!FitPlaneMsac(cs, ct, params.plane_iterations, 0x5eed5u + static_cast<unsigned>(k), &plane))
      break;
    cv::Mat in(size, CV_8U, cv::Scalar(0));
    for (int y = 0; y < size.height; ++y) {
      for (int x = 0; x < size.width; ++x) {
        if (!candidates.at<std::uint8_t>(y, x)) continue;
        const Eigen::Vector3d p = point(x, y);
        if (std::abs(plane.head<3>().dot(p) + plane[3]) <= margin(p.z()))
          in.at<std::uint8_t>(y, x) = 255;
      }
    }
    cv::Mat cc, st, ce;
    const int nc = cv::connectedComponentsWithStats(in, cc, st, ce, 8, CV_32S);
    std::vector<double> area(static_cast<std::size_t>(nc), 0.0);
    for (int y = 0; y < size.height; ++y) {
      for (int x = 0; x < size.width; ++x) {
        const int c = cc.at<int>(y, x);
        if (c) area[static_cast<std::size_t>(c)] += footprint_m2(point(x, y), plane);
      }
    }
    int best = 0;
    for (int c = 1; c < nc; ++c) {
      if (!best || area[static_cast<std::size_t>(c)] > area[static_cast<std::size_t>(best)])
        best = c;
    }
    if (!best || area[static_cast<std::size_t>(best)] < min_area_m2) break;
    const cv::Mat region = cc == best;
    candidates.setTo(0, region);
    support.setTo(255, region);
    r.planes_camera.push_back(plane);
  }
  r.candidates = candidates;
  // Split the candidates at depth edges and creases, then by connectivity.
  cv::Mat inside = candidates.clone();
  if (params.plane_split_dilate_px >= 0) {  // < 0: connectivity alone
    inside.setTo(0, Dilated(r.boundary, params.plane_split_dilate_px));
  }
  cv::Mat extra;
  if (params.plane_background_gap_px >= 0) {
    cv::Mat dist;
    cv::distanceTransform(candidates == 0, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
    if (params.plane_background_low_height_m > 0) {
      // The objects' low rims: pixels higher than plane_background_low_height_m within
      // plane_background_low_reach_px of the candidates and 8-connected to them; the gap is
      // measured from them.
      const cv::Mat low = (height_m > params.plane_background_low_height_m) &
                          (dist <= params.plane_background_low_reach_px);
      dist.release();
      cv::distanceTransform(ConnectedTo(low | candidates, candidates) == 0, dist, cv::DIST_L2,
                            cv::DIST_MASK_PRECISE);
    }
    extra = support & (dist > params.plane_background_gap_px);
  }
  int n = 0;
  cv::Mat labels = SplitAtNecks(inside, params, &n);
  FillEnclosedHoles(candidates, n, params.min_seed_px, &labels);
  if (!confidence.empty() && params.seed_min_confidence > 0 && n > 1) {
    DropUnconfidentRegions(confidence, n, params.seed_min_confidence, &labels);
  }
  FinishSeeds(labels, n, extra, params, &r);
  MergeJoinedSeeds(depth_gradient, curvature, params.plane_merge_gap_px,
                   params.plane_merge_max_edge_fraction, params.plane_merge_rim_max_edge_fraction,
                   params.plane_merge_rim_min_curvature, params.plane_merge_rim_min_bend,
                   params.plane_merge_min_bend, &r);
  if (params.plane_merge_max_edge_fraction > 0)
    MergeEnclosedSeeds(height_m, params.plane_merge_gap_px, &r);
  MergeFrontedSeeds(height_m, depth_m, candidates, params.plane_merge_gap_px,
                    params.plane_merge_float_m, params.plane_merge_front_ring_fraction,
                    params.plane_merge_front_min_share, params.plane_merge_front_max_rise_m, &r);
  SplitSeedsAtPlateaus(pts, dominant, params.plane_plateau_cell_m, params.plane_plateau_min_area_m2,
                       params.plane_plateau_min_step_m, params.min_seed_px, &r);
  return r;
}

}  // namespace armeye
