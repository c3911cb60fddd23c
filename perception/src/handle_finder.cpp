#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>
#include <sstream>
#include <stdexcept>

#include "armeye/perception/handle.hpp"
#include "handle_components.hpp"

namespace armeye {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

bool Fail(std::string* error, const std::string& why) {
  if (error) *error = why;
  return false;
}

// Fraction of fill_cell_m cells of the box's face parallel to the door that hold a point.
double FillFraction(const OrientedBox& box, const std::vector<Eigen::Vector3f>& points,
                    double cell_m) {
  if (points.empty()) return 0.0;
  constexpr int kMaxCells = 512;
  const double a = std::max(box.size_m.x(), 1e-9), b = std::max(box.size_m.y(), 1e-9);
  const int na = std::clamp(static_cast<int>(std::ceil(a / cell_m)), 1, kMaxCells);
  const int nb = std::clamp(static_cast<int>(std::ceil(b / cell_m)), 1, kMaxCells);
  std::vector<char> hit(static_cast<std::size_t>(na * nb), 0);
  for (const Eigen::Vector3f& pf : points) {
    const Eigen::Vector3d local = box.axes * (pf.cast<double>() - box.center_m);
    const int i = std::clamp(static_cast<int>((local.x() / a + 0.5) * na), 0, na - 1);
    const int j = std::clamp(static_cast<int>((local.y() / b + 0.5) * nb), 0, nb - 1);
    hit[static_cast<std::size_t>(j * na + i)] = 1;
  }
  return static_cast<double>(std::count(hit.begin(), hit.end(), 1)) / hit.size();
}

// The horizontal direction from the camera to the median of the points (per coordinate, over
// at most ~4000 of them): where the camera looks.
Eigen::Vector2d ViewDirection(const std::vector<Eigen::Vector2f>& xy,
                              const Eigen::Vector3d& camera) {
  if (xy.empty()) return Eigen::Vector2d::Zero();
  const std::size_t stride = std::max<std::size_t>(1, xy.size() / 4000);
  std::vector<float> xs, ys;
  xs.reserve(xy.size() / stride + 1);
  ys.reserve(xy.size() / stride + 1);
  for (std::size_t i = 0; i < xy.size(); i += stride) {
    xs.push_back(xy[i].x());
    ys.push_back(xy[i].y());
  }
  auto median = [](std::vector<float>& v) {
    auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
    std::nth_element(v.begin(), mid, v.end());
    return static_cast<double>(*mid);
  };
  return Eigen::Vector2d(median(xs) - camera.x(), median(ys) - camera.y());
}

/// Robust (1.4826 MAD) noise of an organized cloud along `view_xy` (unit): the second
/// differences p(c) - (p(c - k) + p(c + k)) / 2 along image rows, which vanish on a plane (up to
/// perspective spacing), divided by sqrt(1.5) for independent noise. Points whose confidence is
/// below min_confidence (when given) are skipped. 0 when fewer than 100 triples exist.
/// `scratch` holds the differences (HandleFinder keeps it across calls).
double LocalNoiseAlongView(const cv::Mat& points, const cv::Mat& confidence, float min_confidence,
                           const Eigen::Vector2d& view_xy, std::vector<float>* scratch) {
  constexpr int kStep = 8;
  if (points.cols <= 2 * kStep || !(view_xy.norm() > 0)) return 0.0;
  const Eigen::Vector2d v = view_xy.normalized();
  const float vx = static_cast<float>(v.x()), vy = static_cast<float>(v.y());
  std::vector<float>& e = *scratch;
  e.clear();
  for (int r = 0; r < points.rows; r += 2) {
    const cv::Vec3f* p = points.ptr<cv::Vec3f>(r);
    const float* cf = confidence.empty() ? nullptr : confidence.ptr<float>(r);
    for (int c = kStep; c + kStep < points.cols; c += 2) {
      const cv::Vec3f &a = p[c - kStep], &b = p[c], &d = p[c + kStep];
      if (!std::isfinite(a[0]) || !std::isfinite(b[0]) || !std::isfinite(d[0])) continue;
      if (cf && !(cf[c] >= min_confidence)) continue;
      e.push_back(
          std::fabs(vx * (b[0] - 0.5f * (a[0] + d[0])) + vy * (b[1] - 0.5f * (a[1] + d[1]))));
    }
  }
  if (e.size() < 100) return 0.0;
  std::vector<float> bin;
  return 1.4826 * static_cast<double>(detail::SelectNonNegative(e, e.size() / 2, &bin)) /
         std::sqrt(1.5);
}

}  // namespace

bool HandleOptions::IsValid(std::string* error) const {
  if (!door.IsValid(error) || !door_views.IsValid(error) || !mean_shift.IsValid(error) ||
      !specks.IsValid(error))
    return false;
  if (min_points < 2) return Fail(error, "min_points must be at least 2");
  if (!(score_noise_sigmas >= 0.0) || !std::isfinite(score_noise_sigmas))
    return Fail(error, "score_noise_sigmas must not be negative");
  if (!(min_door_inlier_fraction >= 0.0 && min_door_inlier_fraction <= 1.0))
    return Fail(error, "min_door_inlier_fraction must be in [0, 1]");
  if (min_handle_points < 1) return Fail(error, "min_handle_points must be at least 1");
  if (!(edge_margin_fraction >= 0.0 && edge_margin_fraction < 0.5))
    return Fail(error, "edge_margin_fraction must be in [0, 0.5)");
  if (!std::isfinite(min_handle_offset_m)) return Fail(error, "min_handle_offset_m must be finite");
  if (!(grow_min_offset_m >= 0.0) || !std::isfinite(grow_min_offset_m))
    return Fail(error, "grow_min_offset_m must not be negative");
  if (!(grow_sigmas >= 0.0) || !std::isfinite(grow_sigmas))
    return Fail(error, "grow_sigmas must not be negative");
  if (!(grow_max_distance_m >= 0.0) || !std::isfinite(grow_max_distance_m))
    return Fail(error, "grow_max_distance_m must not be negative");
  if (!(door_behind_min_fraction >= 0.0 && door_behind_min_fraction <= 1.0))
    return Fail(error, "door_behind_min_fraction must be in [0, 1]");
  if (door_behind_max_steps < 0) return Fail(error, "door_behind_max_steps must not be negative");
  if (!(min_door_fit_confidence >= 0.0 && min_door_fit_confidence <= 1.0))
    return Fail(error, "min_door_fit_confidence must be in [0, 1]");
  if (!(box_front_trim_fraction >= 0.0 && box_front_trim_fraction < 0.5))
    return Fail(error, "box_front_trim_fraction must be in [0, 0.5)");
  if (!(box_round_ratio > 0.0) || !std::isfinite(box_round_ratio))
    return Fail(error, "box_round_ratio must be positive");
  if (!(fill_cell_m > 0.0) || !std::isfinite(fill_cell_m))
    return Fail(error, "fill_cell_m must be positive");
  return true;
}

HandleOptions HandleOptions::Thesis() {
  HandleOptions o;
  o.door.refine_iterations = 1;
  o.door_views.enabled = false;
  o.door.refine_sigmas = 0.0;
  o.edge_margin_fraction = 0.0;
  o.min_handle_offset_m = -1.0;
  o.merge_adjacent_components = false;
  o.grow_into_door = false;
  o.specks.enabled = false;
  o.door.truncated_quadratic_score = false;
  o.door.min_iterations = 0;
  o.door.score_points = 0;
  o.box_round_ratio = 1.0;
  o.door.max_view_angle_deg = 90.0;
  o.door_behind_min_fraction = 0.0;
  o.box_front_trim_fraction = 0.0;
  o.min_door_fit_confidence = 0.0;
  o.score_noise_sigmas = 0.0;
  return o;
}

const char* ToString(HandleStatus status) {
  switch (status) {
    case HandleStatus::kFound:
      return "found";
    case HandleStatus::kEmptyInput:
      return "empty_input";
    case HandleStatus::kNoDoor:
      return "no_door";
    case HandleStatus::kSingleCluster:
      return "single_cluster";
    case HandleStatus::kNoHandle:
      return "no_handle";
  }
  return "unknown";
}

HandleResult FindHandle(const cv::Mat& points_base_m, const Eigen::Vector3d& camera_position_base_m,
                        const HandleOptions& options, const cv::Mat& confidence,
                        const Scan* views) {
  HandleFinder finder(options);
  HandleResult result;
  finder.Find(points_base_m, camera_position_base_m, &result, confidence, views);
  return result;
}

HandleFinder::HandleFinder(const HandleOptions& options) : options_(options) {
  std::string why;
  if (!options_.IsValid(&why)) throw std::invalid_argument("HandleFinder: options: " + why);
}

void HandleFinder::Find(const cv::Mat& points_base_m, const Eigen::Vector3d& camera_position_base_m,
                        HandleResult* out, const cv::Mat& confidence, const Scan* views) {
  if (!points_base_m.empty() && points_base_m.type() != CV_32FC3)
    throw std::invalid_argument("FindHandle: the cloud must be CV_32FC3 (organized, base frame)");
  if (!confidence.empty() &&
      (confidence.type() != CV_32F || confidence.size() != points_base_m.size()))
    throw std::invalid_argument("FindHandle: the confidence must be CV_32F of the cloud's size");
  if (!camera_position_base_m.allFinite())
    throw std::invalid_argument("FindHandle: the camera position is not finite");
  const HandleOptions& options = options_;

  // A fresh result that keeps the previous one's image memory.
  HandleResult& result = *out;
  {
    cv::Mat mask = std::move(result.handle_mask), ids = std::move(result.cluster_ids);
    result = HandleResult{};
    result.handle_mask = std::move(mask);
    result.cluster_ids = std::move(ids);
  }
  const int rows = points_base_m.rows, cols = points_base_m.cols;
  result.handle_mask.create(rows, cols, CV_8U);
  result.handle_mask.setTo(0);
  result.cluster_ids.create(rows, cols, CV_32S);
  result.cluster_ids.setTo(-1);
  const cv::Mat pts = points_base_m.isContinuous() ? points_base_m : points_base_m.clone();
  const cv::Vec3f* p = pts.ptr<cv::Vec3f>();

  // Step 1: the door line on the x-y projection (eqs. 2.7-2.10).
  auto t0 = Clock::now();
  std::vector<int>& pixel = pixel_;
  std::vector<Eigen::Vector2f>& xy = xy_;
  pixel.clear();
  xy.clear();
  pixel.reserve(static_cast<std::size_t>(rows * cols));
  xy.reserve(static_cast<std::size_t>(rows * cols));
  // The points the door line is fitted to (door_xy_): the confident ones when a confidence is
  // given.
  const cv::Mat confidence_c =
      confidence.empty() || confidence.isContinuous() ? confidence : confidence.clone();
  const float* cf = confidence_c.empty() ? nullptr : confidence_c.ptr<float>();
  const float min_conf = static_cast<float>(options.min_door_fit_confidence);
  door_xy_.clear();
  int first_row = rows, last_row = -1;
  for (int r = 0; r < rows; ++r) {
    const std::size_t before = pixel.size();
    for (int i = r * cols; i < (r + 1) * cols; ++i) {
      if (!std::isfinite(p[i][0]) || !std::isfinite(p[i][1]) || !std::isfinite(p[i][2])) continue;
      pixel.push_back(i);
      xy.emplace_back(p[i][0], p[i][1]);
      if (cf && cf[i] >= min_conf) door_xy_.emplace_back(p[i][0], p[i][1]);
    }
    if (pixel.size() == before) continue;
    first_row = std::min(first_row, r);
    last_row = r;
  }
  const int n = static_cast<int>(pixel.size());
  result.n_finite_points = n;
  if (n < options.min_points) {
    result.status = HandleStatus::kEmptyInput;
    result.detail =
        std::to_string(n) + " finite points, need " + std::to_string(options.min_points);
    result.timings.door_ms = MsSince(t0);
    return;
  }
  const std::vector<Eigen::Vector2f>* fit =
      cf && static_cast<int>(door_xy_.size()) >= options.min_points ? &door_xy_ : &xy;
  const int n_fit = static_cast<int>(fit->size());
  result.confidence.n_door_fit_points = n_fit;
  DoorLine line;
  const Eigen::Vector2d view = ViewDirection(*fit, camera_position_base_m);
  DoorLineOptions door = options.door;
  if (options.score_noise_sigmas > 0.0 && door.truncated_quadratic_score) {
    const double noise_m = LocalNoiseAlongView(points_base_m, confidence,
                                               static_cast<float>(options.min_door_fit_confidence),
                                               view, &noise_scratch_);
    result.confidence.local_noise_m = noise_m;
    door.score_threshold_m = std::clamp(options.score_noise_sigmas * noise_m,
                                        std::min(door.ScoreThresholdM(), door.inlier_threshold_m),
                                        door.inlier_threshold_m);
  }
  result.confidence.score_threshold_m = door.ScoreThresholdM();
  bool have_line = FitDoorLine(*fit, door, &line, view);
  // The door is the farthest structure facing the camera: refit behind the line while enough
  // points lie there.
  for (int step = 0;
       have_line && options.door_behind_min_fraction > 0 && step < options.door_behind_max_steps;
       ++step) {
    Eigen::Vector2d nrm = line.normal;
    if (nrm.dot(camera_position_base_m.head<2>() - line.point_m) < 0) nrm = -nrm;
    const float bx = static_cast<float>(nrm.x()), by = static_cast<float>(nrm.y());
    const float limit =
        static_cast<float>(nrm.dot(line.point_m) - 2.0 * options.door.inlier_threshold_m);
    const std::size_t need =
        static_cast<std::size_t>(std::ceil(options.door_behind_min_fraction * n_fit));
    std::vector<Eigen::Vector2f>& behind = behind_;
    behind.clear();
    for (const Eigen::Vector2f& q : *fit)
      if (bx * q.x() + by * q.y() < limit) behind.push_back(q);
    if (behind.size() < need) break;
    DoorLine far;
    if (!FitDoorLine(behind, door, &far, view) || static_cast<std::size_t>(far.n_inliers) < need)
      break;
    line = far;
    ++result.confidence.door_behind_steps;
  }
  if (have_line && views != nullptr && options.door_views.enabled) {
    result.confidence.door_views =
        RefineDoorLineInViews(points_base_m, *views, options.door_views, &line);
    if (result.confidence.door_views.refined)
      line.n_inliers = CountDoorLineInliers(*fit, line, options.door.inlier_threshold_m);
  }
  const double inlier_fraction = have_line ? static_cast<double>(line.n_inliers) / n_fit : 0.0;
  result.confidence.door_inlier_fraction = inlier_fraction;
  if (!have_line || inlier_fraction < options.min_door_inlier_fraction) {
    result.status = HandleStatus::kNoDoor;
    std::ostringstream s;
    s << "no vertical plane holds " << options.min_door_inlier_fraction * 100
      << " % of the points (best " << inlier_fraction * 100 << " %)";
    result.detail = s.str();
    result.timings.door_ms = MsSince(t0);
    return;
  }
  Eigen::Vector2d normal = line.normal;
  if (normal.dot(camera_position_base_m.head<2>() - line.point_m) < 0) normal = -normal;
  result.door_normal_base = Eigen::Vector3d(normal.x(), normal.y(), 0.0);
  result.door_offset_m = normal.dot(line.point_m);
  result.timings.door_ms = MsSince(t0);

  // Step 2: mean shift on the offsets along the door normal (eq. 2.11).
  t0 = Clock::now();
  std::vector<float>& offset = offset_;
  offset.resize(static_cast<std::size_t>(n));
  const float nx = static_cast<float>(normal.x()), ny = static_cast<float>(normal.y());
  const float d0 = static_cast<float>(result.door_offset_m);
  for (int k = 0; k < n; ++k)
    offset[static_cast<std::size_t>(k)] =
        nx * xy[static_cast<std::size_t>(k)].x() + ny * xy[static_cast<std::size_t>(k)].y() - d0;
  MeanShift1D(offset, options.mean_shift, &mean_shift_);
  const MeanShiftResult& ms = mean_shift_;
  int* cid = result.cluster_ids.ptr<int>();
  // The door cluster holds most of the RANSAC inliers.
  {
    std::vector<int> votes(ms.modes_m.size(), 0);
    const float t = static_cast<float>(options.door.inlier_threshold_m);
    for (int k = 0; k < n; ++k) {
      const int label = ms.labels[static_cast<std::size_t>(k)];
      cid[pixel[static_cast<std::size_t>(k)]] = label;
      votes[static_cast<std::size_t>(label)] += std::fabs(offset[static_cast<std::size_t>(k)]) < t;
    }
    result.door_cluster =
        static_cast<int>(std::max_element(votes.begin(), votes.end()) - votes.begin());
  }
  result.cluster_offsets_m = ms.modes_m;
  result.cluster_counts = ms.counts;
  const int significant = static_cast<int>(std::count_if(
      ms.counts.begin(), ms.counts.end(), [&](int c) { return c >= options.min_handle_points; }));
  result.timings.mean_shift_ms = MsSince(t0);
  if (significant <= 1) {
    result.status = HandleStatus::kSingleCluster;
    result.detail = "one cluster along the door normal: the handle cannot be told from the door";
    return;
  }

  // Step 3: components; remove those touching top and bottom; keep the largest in front.
  t0 = Clock::now();
  cv::Mat& component_ids = component_ids_;
  std::vector<ComponentStats>& stats = stats_;
  LabelClusterComponents(result.cluster_ids, &component_ids, &stats);
  const int margin = static_cast<int>(std::floor(options.edge_margin_fraction * rows));
  const double door_mode = ms.modes_m[static_cast<std::size_t>(result.door_cluster)];
  auto candidate = [&](const ComponentStats& s) {
    const bool through = s.min_row <= first_row + margin && s.max_row >= last_row - margin;
    if (through) return false;
    if (options.min_handle_offset_m < 0) return true;
    return ms.modes_m[static_cast<std::size_t>(s.cluster)] - door_mode >=
           options.min_handle_offset_m;
  };
  std::vector<char>& is_candidate = flags_;
  is_candidate.assign(stats.size(), 0);
  int largest = -1;
  for (std::size_t c = 0; c < stats.size(); ++c) {
    is_candidate[c] = candidate(stats[c]) ? 1 : 0;
    if (is_candidate[c] &&
        (largest < 0 || stats[c].n_pixels > stats[static_cast<std::size_t>(largest)].n_pixels))
      largest = static_cast<int>(c);
  }
  if (largest < 0 ||
      stats[static_cast<std::size_t>(largest)].n_pixels < options.min_handle_points) {
    result.status = HandleStatus::kNoHandle;
    result.detail = largest < 0
                        ? "every component touches the top and bottom rows or lies on or "
                          "behind the door"
                        : "the largest candidate component has only " +
                              std::to_string(stats[static_cast<std::size_t>(largest)].n_pixels) +
                              " points";
    result.timings.components_ms = MsSince(t0);
    return;
  }
  result.handle_cluster = stats[static_cast<std::size_t>(largest)].cluster;
  const int* comp = component_ids.ptr<int>();
  cv::Mat& handle_pixels = handle_pixels_;
  handle_pixels.create(rows, cols, CV_8U);
  handle_pixels.setTo(0);
  std::uint8_t* hp = handle_pixels.ptr<std::uint8_t>();
  // The largest component's pixels (within its bounding rectangle).
  std::vector<int>& queue = queue_;
  queue.clear();
  {
    const ComponentStats& s = stats[static_cast<std::size_t>(largest)];
    for (int r = s.min_row; r <= s.max_row; ++r)
      for (int c = s.min_col; c <= s.max_col; ++c)
        if (comp[r * cols + c] == largest) {
          hp[r * cols + c] = 255;
          queue.push_back(r * cols + c);
        }
  }
  // Flood from it through every candidate pixel: the candidate components that touch it in the
  // image join it; pieces joined only across a 3-D jump are judged by the speck rejection below.
  // Visits the 8 neighbours of queue[from..] (and of what joins), adding the eligible ones; the
  // neighbours found not eligible are appended to *rejected when given. Returns the count added.
  const int neighbour[8] = {-cols - 1, -cols, -cols + 1, -1, 1, cols - 1, cols, cols + 1};
  auto flood = [&](std::size_t from, auto&& eligible, std::vector<int>* rejected) {
    int added = 0;
    auto visit = [&](int j) {
      if (hp[j]) return;
      if (!eligible(j)) {
        if (rejected) rejected->push_back(j);
        return;
      }
      hp[j] = 255;
      queue.push_back(j);
      ++added;
    };
    for (std::size_t q = from; q < queue.size(); ++q) {
      const int i = queue[q], r = i / cols, c = i % cols;
      if (r > 0 && r + 1 < rows && c > 0 && c + 1 < cols) {
        for (const int o : neighbour) visit(i + o);
        continue;
      }
      for (int rr = std::max(0, r - 1); rr <= std::min(rows - 1, r + 1); ++rr)
        for (int cc = std::max(0, c - 1); cc <= std::min(cols - 1, c + 1); ++cc)
          if (rr != r || cc != c) visit(rr * cols + cc);
    }
    return added;
  };
  // The merge's rejected neighbours: every pixel next to the region that is not in it, where
  // the growth below starts (it need not visit the region's inside again).
  std::vector<int>& frontier = frontier_;
  frontier.clear();
  if (options.merge_adjacent_components) {
    std::vector<char> merged(stats.size(), 0);
    merged[static_cast<std::size_t>(largest)] = 1;
    flood(
        0,
        [&](int j) {
          if (comp[j] < 0 || !is_candidate[static_cast<std::size_t>(comp[j])]) return false;
          merged[static_cast<std::size_t>(comp[j])] = 1;
          return true;
        },
        &frontier);
    result.confidence.n_merged_components =
        static_cast<int>(std::count(merged.begin(), merged.end(), 1)) - 1;
  }
  result.confidence.door_noise_m = line.residual_sigma_m;
  if (options.grow_into_door) {
    // Pixels of the door cluster standing out of the door, near the handle, reached from it.
    const double tau =
        std::max(options.grow_min_offset_m, options.grow_sigmas * line.residual_sigma_m);
    const Eigen::Vector3d across(-normal.y(), normal.x(), 0.0);
    double a_lo = INFINITY, a_hi = -INFINITY, u_lo = INFINITY, u_hi = -INFINITY;
    for (const int i : queue) {
      const double a = across.x() * p[i][0] + across.y() * p[i][1];
      a_lo = std::min(a_lo, a);
      a_hi = std::max(a_hi, a);
      u_lo = std::min(u_lo, static_cast<double>(p[i][2]));
      u_hi = std::max(u_hi, static_cast<double>(p[i][2]));
    }
    const double g = options.grow_max_distance_m;
    // The window and the offsets from the door's mode in float: these loops visit most pixels.
    const float ax = static_cast<float>(across.x()), ay = static_cast<float>(across.y());
    const float wa_lo = static_cast<float>(a_lo - g), wa_hi = static_cast<float>(a_hi + g);
    const float wu_lo = static_cast<float>(u_lo - g), wu_hi = static_cast<float>(u_hi + g);
    const float mode_offset = d0 + static_cast<float>(door_mode);
    auto in_window = [&](int i) {
      const float a = ax * p[i][0] + ay * p[i][1];
      return a >= wa_lo && a <= wa_hi && p[i][2] >= wu_lo && p[i][2] <= wu_hi;
    };
    auto offset_of = [&](int i) { return nx * p[i][0] + ny * p[i][1] - mode_offset; };
    const int door_cluster = result.door_cluster;
    // Below tau: an offset band that the door's (symmetric) noise cannot explain. Histogram of
    // the door-cluster offsets near the handle at 1 mm; at +o a base (rose) adds points that -o
    // lacks. The band is the run of bins around the largest excess where more than half of the
    // points at +o are excess.
    double band_lo = INFINITY, band_hi = -INFINITY;
    if (options.grow_excess_band && tau > options.grow_min_offset_m) {
      constexpr double kBin = 0.001;
      const int half = static_cast<int>(std::ceil(tau / kBin)) + 1;
      std::vector<double> hist(static_cast<std::size_t>(2 * half + 1), 0.0);
      // Only the image rectangle around the handle can hold points within g of it: the
      // handle's pixel box widened by g at the handle's own pixels-per-metre (times 2).
      int r0 = rows, r1 = -1, c0 = cols, c1 = -1;
      for (const int i : queue) {
        r0 = std::min(r0, i / cols);
        r1 = std::max(r1, i / cols);
        c0 = std::min(c0, i % cols);
        c1 = std::max(c1, i % cols);
      }
      const double extent_m = std::max({a_hi - a_lo, u_hi - u_lo, 1e-3});
      const double px_per_m = std::max(r1 - r0, c1 - c0) / extent_m;
      const int m = static_cast<int>(std::ceil(2.0 * g * px_per_m)) + 1;
      // Per row, first every pixel's bin (-1: not counted) in a branch-free loop, then the
      // counts. The bin is round(o / kBin) + half, as a truncation of a non-negative value.
      const int c_lo = std::max(0, c0 - m), c_hi = std::min(cols - 1, c1 + m);
      std::vector<int>& bins = bins_;
      bins.resize(static_cast<std::size_t>(c_hi - c_lo + 1));
      const float per_bin = static_cast<float>(1.0 / kBin), top = 2.0f * half + 1.0f;
      for (int r = std::max(0, r0 - m); r <= std::min(rows - 1, r1 + m); ++r) {
        const int base = r * cols;
        for (int c = c_lo; c <= c_hi; ++c) {
          const int i = base + c;
          const float a = ax * p[i][0] + ay * p[i][1], z = p[i][2];
          const float shifted = offset_of(i) * per_bin + (half + 0.5f);
          const bool counted = cid[i] == door_cluster && a >= wa_lo && a <= wa_hi && z >= wu_lo &&
                               z <= wu_hi && shifted >= 0.0f && shifted < top;
          // Clamped first: a NaN point (never counted) must not reach the conversion.
          const int b = static_cast<int>(std::min(std::max(shifted, 0.0f), top - 1.0f));
          bins[static_cast<std::size_t>(c - c_lo)] = counted ? b : -1;
        }
        for (const int b : bins)
          if (b >= 0) hist[static_cast<std::size_t>(b)] += 1.0;
      }
      auto at = [&](int b) {  // 3-bin smoothing
        double v = 0;
        for (int d = -1; d <= 1; ++d)
          if (b + d >= -half && b + d <= half) v += hist[static_cast<std::size_t>(b + d + half)];
        return v;
      };
      const int b0 = static_cast<int>(std::ceil(options.grow_min_offset_m / kBin));
      int best = -1;
      double best_excess = 0.0;
      for (int b = b0; b < half; ++b) {
        const double excess = at(b) - at(-b);
        if (excess > best_excess && excess > options.grow_excess_fraction * at(b)) {
          best_excess = excess;
          best = b;
        }
      }
      if (best > 0 && best_excess >= options.min_handle_points) {
        int lo = best, hi = best;
        auto strong = [&](int b) { return at(b) - at(-b) > options.grow_excess_fraction * at(b); };
        while (lo - 1 >= b0 && strong(lo - 1)) --lo;
        while (hi + 1 < half && strong(hi + 1)) ++hi;
        band_lo = (lo - 0.5) * kBin;
        band_hi = (hi + 0.5) * kBin;
      }
    }
    result.confidence.grow_band_m[0] = std::isfinite(band_lo) ? band_lo : 0.0;
    result.confidence.grow_band_m[1] = std::isfinite(band_hi) ? band_hi : 0.0;
    const float tau_f = static_cast<float>(tau);
    const float band_lo_f = static_cast<float>(band_lo), band_hi_f = static_cast<float>(band_hi);
    auto grows = [&](int i) {
      if (cid[i] != door_cluster) return false;
      const float o = offset_of(i);
      if (o < tau_f && !(o >= band_lo_f && o <= band_hi_f)) return false;
      return in_window(i);
    };
    int grown = 0;
    if (options.merge_adjacent_components) {  // the merge above gathered the frontier
      const std::size_t from = queue.size();
      for (const int j : frontier)
        if (!hp[j] && grows(j)) {
          hp[j] = 255;
          queue.push_back(j);
          ++grown;
        }
      grown += flood(from, grows, nullptr);
    } else {
      grown = flood(0, grows, nullptr);
    }
    result.confidence.n_grown_points = grown;
  }
  RejectSpecks(pts, handle_pixels, options.specks, &result.handle_mask,
               &result.confidence.n_speck_points);
  result.timings.components_ms = MsSince(t0);

  // Step 4: the box (eqs. 2.12-2.15) and how sure we are.
  t0 = Clock::now();
  std::vector<Eigen::Vector3f>& handle_points = handle_points_;
  handle_points.clear();
  const std::uint8_t* hm = result.handle_mask.ptr<std::uint8_t>();
  for (const int i : queue)  // every handle pixel was queued; specks are 0 in the mask now
    if (hm[i]) handle_points.emplace_back(p[i][0], p[i][1], p[i][2]);
  if (static_cast<int>(handle_points.size()) < options.min_handle_points) {
    result.status = HandleStatus::kNoHandle;
    result.handle_mask.setTo(0);
    result.detail = "only " + std::to_string(handle_points.size()) +
                    " handle points are left after removing specks";
    result.timings.box_ms = MsSince(t0);
    return;
  }
  result.box = FitHandleBox(handle_points, result.door_normal_base, result.door_offset_m,
                            options.box_round_ratio, options.box_front_trim_fraction);
  result.n_points = static_cast<int>(handle_points.size());
  HandleConfidence& conf = result.confidence;
  conf.n_points = result.n_points;
  const double handle_mode = ms.modes_m[static_cast<std::size_t>(result.handle_cluster)];
  conf.separation_m = handle_mode - door_mode;
  const double handle_density = ms.mode_density[static_cast<std::size_t>(result.handle_cluster)];
  conf.valley_ratio =
      handle_density > 0
          ? std::min(1.0, ms.LowestDensityBetween(result.door_cluster, result.handle_cluster) /
                              handle_density)
          : 1.0;
  conf.fill_fraction = FillFraction(result.box, handle_points, options.fill_cell_m);
  result.status = HandleStatus::kFound;
  result.timings.box_ms = MsSince(t0);
}

}  // namespace armeye
