// Beyond the thesis: the door line of step 1 refined against the scan's images (each edge pixel
// near the door placed in depth by a sweep of its own, the line refitted to those points; see
// DoorViewOptions).
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "armeye/perception/handle_steps.hpp"

namespace armeye {
namespace {

// Bilinear grey level of a CV_8U image at (u, v); the caller keeps (u, v) in [0, w-1) x [0, h-1).
float Bilinear(const cv::Mat& image, float u, float v) {
  const int x = static_cast<int>(u), y = static_cast<int>(v);
  const float ax = u - static_cast<float>(x), ay = v - static_cast<float>(y);
  const std::uint8_t* r0 = image.ptr<std::uint8_t>(y) + x;
  const std::uint8_t* r1 = image.ptr<std::uint8_t>(y + 1) + x;
  const float top = r0[0] + ax * (static_cast<float>(r0[1]) - r0[0]);
  const float bottom = r1[0] + ax * (static_cast<float>(r1[1]) - r1[0]);
  return top + ay * (bottom - top);
}

struct View {
  cv::Mat grey;        // CV_8U
  Eigen::Matrix3f Rt;  // base -> camera rotation
  Eigen::Vector3f C;   // camera centre, base frame
};

// Projects a base-frame point into a view: false when behind it or not inside the interpolation
// domain of its image.
bool ProjectInto(const PinholeCamera& camera, const View& view, const Eigen::Vector3f& X_base,
                 float* u, float* v) {
  const Eigen::Vector3f pc = view.Rt * (X_base - view.C);
  if (!(pc.z() > 1e-6f)) return false;
  if (camera.HasDistortion()) {
    Eigen::Vector2d uv;
    if (!camera.Project(pc.cast<double>(), &uv)) return false;
    *u = static_cast<float>(uv.x());
    *v = static_cast<float>(uv.y());
  } else {
    *u = static_cast<float>(camera.fx * pc.x() / pc.z() + camera.cx);
    *v = static_cast<float>(camera.fy * pc.y() / pc.z() + camera.cy);
  }
  return *u >= 0.0f && *v >= 0.0f && *u < static_cast<float>(view.grey.cols - 1) &&
         *v < static_cast<float>(view.grey.rows - 1);
}

cv::Mat Grey(const cv::Mat& image) {
  if (image.type() == CV_8UC1) return image;
  cv::Mat grey;
  if (image.type() == CV_8UC3) {
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
    return grey;
  }
  return cv::Mat();
}

}  // namespace

bool DoorViewOptions::IsValid(std::string* error) const {
  auto fail = [error](const char* why) {
    if (error) *error = why;
    return false;
  };
  if (!(min_gradient >= 0.0) || !std::isfinite(min_gradient))
    return fail("door_views.min_gradient must not be negative");
  if (!(band_m > 0.0) || !std::isfinite(band_m)) return fail("door_views.band_m must be positive");
  if (max_pixels < 1 || min_pixels < 1 || min_pixels > max_pixels)
    return fail("door_views: need 1 <= min_pixels <= max_pixels");
  if (max_views < 1) return fail("door_views.max_views must be at least 1");
  if (contour_px < 1) return fail("door_views.contour_px must be at least 1");
  if (!(search_offset_m >= 0.0) || !std::isfinite(search_offset_m) ||
      !(search_angle_deg >= 0.0 && search_angle_deg < 45.0))
    return fail("door_views: search_offset_m >= 0 and search_angle_deg in [0, 45) required");
  if (!(residual_cap > 0.0) || !std::isfinite(residual_cap))
    return fail("door_views.residual_cap must be positive");
  if (!(sweep_step_m > 0.0) || !std::isfinite(sweep_step_m) || !(search_offset_m >= sweep_step_m))
    return fail("door_views: need 0 < sweep_step_m <= search_offset_m");
  if (!(distinct_ratio > 0.0 && distinct_ratio <= 1.0))
    return fail("door_views.distinct_ratio must be in (0, 1]");
  if (!(point_threshold_m > 0.0) || !std::isfinite(point_threshold_m))
    return fail("door_views.point_threshold_m must be positive");
  if (!(min_inlier_fraction >= 0.0 && min_inlier_fraction <= 1.0))
    return fail("door_views.min_inlier_fraction must be in [0, 1]");
  return true;
}

DoorViewRefinement RefineDoorLineInViews(const cv::Mat& points_base_m, const Scan& scan,
                                         const DoorViewOptions& options, DoorLine* line) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("RefineDoorLineInViews: " + why);
  DoorViewRefinement info;
  if (!options.enabled || points_base_m.empty() || points_base_m.type() != CV_32FC3 ||
      scan.frames.size() < 2 || scan.reference < 0 ||
      scan.reference >= static_cast<int>(scan.frames.size()))
    return info;
  const PinholeCamera& camera = scan.camera;
  auto make_view = [](const ScanFrame& f) {
    View v;
    v.grey = Grey(f.image);
    v.Rt = f.T_base_camera.rotation().transpose().cast<float>();
    v.C = f.T_base_camera.translation().cast<float>();
    return v;
  };
  const View ref = make_view(scan.ref());
  if (ref.grey.empty() || ref.grey.cols < 8 || ref.grey.rows < 8) return info;

  // The reference pixels: high gradient, point within band_m of step 1's line.
  const Eigen::Vector2d n0 = line->normal.normalized();
  const double d0 = n0.dot(line->point_m);
  const int rows = points_base_m.rows, cols = points_base_m.cols;
  const int stride = std::max(1, static_cast<int>(std::sqrt(rows * cols / 40000.0)));
  struct Pixel {
    Eigen::Vector3f ray;  // from the reference centre, base frame
    float grey;
  };
  const float min_g2 = static_cast<float>(options.min_gradient * options.min_gradient);
  // On the strided grid: the points standing out of the door toward the camera by more than
  // 1.5 band_m (a handle, a frame), without isolated noise points (a 3x3 opening), dilated by
  // contour_px: beside such a silhouette the door is hidden or uncovered in the other views.
  const double toward = n0.dot(ref.C.head<2>().cast<double>()) - d0 >= 0.0 ? 1.0 : -1.0;
  const int grid_rows = (rows + stride - 1) / stride, grid_cols = (cols + stride - 1) / stride;
  cv::Mat band(grid_rows, grid_cols, CV_8U, cv::Scalar(0));
  cv::Mat proud(grid_rows, grid_cols, CV_8U, cv::Scalar(0));
  for (int gy = 0; gy < grid_rows; ++gy) {
    const cv::Vec3f* row = points_base_m.ptr<cv::Vec3f>(gy * stride);
    std::uint8_t* b = band.ptr<std::uint8_t>(gy);
    std::uint8_t* o = proud.ptr<std::uint8_t>(gy);
    for (int gx = 0; gx < grid_cols; ++gx) {
      const cv::Vec3f& q = row[gx * stride];
      if (!std::isfinite(q[0]) || !std::isfinite(q[1]) || !std::isfinite(q[2])) continue;
      const double offset = toward * (n0.x() * q[0] + n0.y() * q[1] - d0);
      b[gx] = std::fabs(offset) < options.band_m ? 255 : 0;
      o[gx] = offset >= 1.5 * options.band_m ? 255 : 0;
    }
  }
  const cv::Mat square = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3));
  cv::morphologyEx(proud, proud, cv::MORPH_OPEN, square);
  const int radius = (options.contour_px + stride - 1) / stride;
  cv::dilate(
      proud, proud,
      cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * radius + 1, 2 * radius + 1)));
  band.setTo(0, proud);
  std::vector<Pixel> pixels;
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  const bool same_grid = !camera.HasDistortion() && rows == ref.grey.rows && cols == ref.grey.cols;
  for (int gy = 0; gy < grid_rows; ++gy) {
    const cv::Vec3f* row = points_base_m.ptr<cv::Vec3f>(gy * stride);
    const std::uint8_t* b = band.ptr<std::uint8_t>(gy);
    for (int gx = 0; gx < grid_cols; ++gx) {
      if (!b[gx]) continue;
      const cv::Vec3f& p = row[gx * stride];
      const Eigen::Vector3f X(p[0], p[1], p[2]);
      float u = static_cast<float>(gx * stride), v = static_cast<float>(gy * stride);
      // The cloud on the image's own grid (no distortion): its pixel is the image pixel.
      if (!same_grid && !ProjectInto(camera, ref, X, &u, &v)) continue;
      if (u < 1.0f || v < 1.0f || u >= ref.grey.cols - 2.0f || v >= ref.grey.rows - 2.0f) continue;
      const float ix = 0.5f * (Bilinear(ref.grey, u + 1, v) - Bilinear(ref.grey, u - 1, v));
      const float iy = 0.5f * (Bilinear(ref.grey, u, v + 1) - Bilinear(ref.grey, u, v - 1));
      if (ix * ix + iy * iy < min_g2) continue;
      pixels.push_back({X - ref.C, Bilinear(ref.grey, u, v)});
      centroid += Eigen::Vector2d(p[0], p[1]);
    }
  }
  if (static_cast<int>(pixels.size()) < options.min_pixels) return info;
  centroid /= static_cast<double>(pixels.size());
  if (static_cast<int>(pixels.size()) > options.max_pixels) {
    const double step = static_cast<double>(pixels.size()) / options.max_pixels;
    std::vector<Pixel> kept;
    kept.reserve(static_cast<std::size_t>(options.max_pixels));
    for (int k = 0; k < options.max_pixels; ++k)
      kept.push_back(pixels[static_cast<std::size_t>(k * step)]);
    pixels.swap(kept);
  }

  // The other views, evenly spread over the scan.
  std::vector<int> others;
  for (int j = 0; j < static_cast<int>(scan.frames.size()); ++j)
    if (j != scan.reference && !scan.frames[static_cast<std::size_t>(j)].image.empty())
      others.push_back(j);
  std::vector<View> views;
  const int n_views = std::min<int>(options.max_views, static_cast<int>(others.size()));
  for (int k = 0; k < n_views; ++k) {
    const int pick =
        n_views == 1 ? static_cast<int>(others.size()) - 1
                     : static_cast<int>(std::lround(k * (others.size() - 1.0) / (n_views - 1.0)));
    View v =
        make_view(scan.frames[static_cast<std::size_t>(others[static_cast<std::size_t>(pick)])]);
    if (!v.grey.empty() && v.grey.size() == ref.grey.size()) views.push_back(std::move(v));
  }
  if (views.empty()) return info;

  // Per pixel, a plane sweep of that pixel alone: the offset from step 1's plane (along the
  // normal, where its ray meets the parallel plane) at which the other views agree best, kept when
  // that minimum is distinct.
  const float cap2 = static_cast<float>(options.residual_cap * options.residual_cap);
  const int half =
      std::max(1, static_cast<int>(std::lround(options.search_offset_m / options.sweep_step_m)));
  const int steps = 2 * half + 1;
  const float nx = static_cast<float>(n0.x()), ny = static_cast<float>(n0.y());
  const float along_origin = nx * ref.C.x() + ny * ref.C.y();
  std::vector<Eigen::Vector2f> found(pixels.size(), Eigen::Vector2f::Constant(NAN));
  const bool distorted = camera.HasDistortion();
  const float fx = static_cast<float>(camera.fx), fy = static_cast<float>(camera.fy);
  const float cx = static_cast<float>(camera.cx), cy = static_cast<float>(camera.cy);
  cv::parallel_for_(cv::Range(0, static_cast<int>(pixels.size())), [&](const cv::Range& range) {
    std::vector<float> cost(static_cast<std::size_t>(steps)), lambdas(cost.size());
    std::vector<int> samples(cost.size());
    for (int i = range.start; i < range.end; ++i) {
      const Pixel& px = pixels[static_cast<std::size_t>(i)];
      const float denom = nx * px.ray.x() + ny * px.ray.y();
      if (std::fabs(denom) < 1e-9f) continue;
      for (int k = 0; k < steps; ++k) {
        const float offset = static_cast<float>((k - half) * options.sweep_step_m);
        lambdas[static_cast<std::size_t>(k)] =
            (static_cast<float>(d0) + offset - along_origin) / denom;
      }
      std::fill(cost.begin(), cost.end(), 0.0f);
      std::fill(samples.begin(), samples.end(), 0);
      for (const View& view : views) {
        // The ray in this view's frame: a + lambda b.
        const Eigen::Vector3f a = view.Rt * (ref.C - view.C), b = view.Rt * px.ray;
        const float w1 = static_cast<float>(view.grey.cols - 1),
                    h1 = static_cast<float>(view.grey.rows - 1);
        for (int k = 0; k < steps; ++k) {
          const float lambda = lambdas[static_cast<std::size_t>(k)];
          if (!(lambda > 0.0f)) continue;
          const Eigen::Vector3f pc = a + lambda * b;
          if (!(pc.z() > 1e-6f)) continue;
          float u = 0, v = 0;
          if (distorted) {
            if (!ProjectInto(camera, view, ref.C + lambda * px.ray, &u, &v)) continue;
          } else {
            u = fx * pc.x() / pc.z() + cx;
            v = fy * pc.y() / pc.z() + cy;
            if (!(u >= 0.0f && v >= 0.0f && u < w1 && v < h1)) continue;
          }
          const float e = Bilinear(view.grey, u, v) - px.grey;
          cost[static_cast<std::size_t>(k)] += std::min(e * e, cap2);
          ++samples[static_cast<std::size_t>(k)];
        }
      }
      int best = -1;
      for (int k = 0; k < steps; ++k) {
        const auto kk = static_cast<std::size_t>(k);
        cost[kk] = 2 * samples[kk] >= static_cast<int>(views.size())
                       ? cost[kk] / static_cast<float>(samples[kk])
                       : std::numeric_limits<float>::infinity();
        if (std::isfinite(cost[kk]) &&
            (best < 0 || cost[kk] < cost[static_cast<std::size_t>(best)]))
          best = k;
      }
      if (best <= 0 || best >= steps - 1) continue;  // none, or at the end of the sweep
      // Distinct: every offset more than 3 steps away costs clearly more (not an edge along the
      // baseline, not a repeated pattern).
      const float c0 = cost[static_cast<std::size_t>(best)];
      float rival = std::numeric_limits<float>::infinity();
      for (int k = 0; k < steps; ++k)
        if (std::abs(k - best) > 3) rival = std::min(rival, cost[static_cast<std::size_t>(k)]);
      if (!(c0 < options.distinct_ratio * rival)) continue;
      const float cm = cost[static_cast<std::size_t>(best - 1)],
                  cp = cost[static_cast<std::size_t>(best + 1)];
      const float curvature = cm - 2.0f * c0 + cp;
      const float sub = curvature > 0.0f ? 0.5f * (cm - cp) / curvature : 0.0f;
      const float offset =
          static_cast<float>((best - half + std::clamp(sub, -0.5f, 0.5f)) * options.sweep_step_m);
      const float lambda = (static_cast<float>(d0) + offset - along_origin) / denom;
      const Eigen::Vector3f X = ref.C + lambda * px.ray;
      found[static_cast<std::size_t>(i)] = X.head<2>();
    }
  });
  std::vector<Eigen::Vector2f> door_xy;
  for (const Eigen::Vector2f& q : found)
    if (q.allFinite()) door_xy.push_back(q);
  info.n_pixels = static_cast<int>(pixels.size());
  info.n_views = static_cast<int>(views.size());
  info.n_points = static_cast<int>(door_xy.size());
  if (info.n_points < options.min_pixels) return info;

  // The door line through those points: step 1's fit (RANSAC + refinement to the fixed point)
  // with a threshold for their sub-millimetre precision, within search_angle_deg of step 1.
  DoorLineOptions fit_options;
  fit_options.inlier_threshold_m = options.point_threshold_m;
  fit_options.score_threshold_m = 0.0;
  fit_options.min_iterations = 200;
  fit_options.score_points = 0;
  fit_options.max_view_angle_deg = std::max(options.search_angle_deg, 1e-3);
  DoorLine fit;
  if (!FitDoorLine(door_xy, fit_options, &fit, n0)) return info;
  info.n_inliers = fit.n_inliers;
  info.residual_sigma_m = fit.residual_sigma_m;
  if (fit.n_inliers < options.min_pixels / 2 ||
      fit.n_inliers < options.min_inlier_fraction * info.n_points)
    return info;
  Eigen::Vector2d n = fit.normal.normalized();
  if (n.dot(n0) < 0.0) n = -n;
  info.angle_change_deg = std::atan2(n0.x() * n.y() - n0.y() * n.x(), n0.dot(n)) * 180.0 / M_PI;
  info.offset_change_m = n.dot(fit.point_m) - n.dot(centroid - (n0.dot(centroid) - d0) * n0);
  // The more precise of the two: exact depth (residual spread of a few hundredths of a
  // millimetre) keeps its line.
  if (options.keep_more_precise_cloud && !(fit.residual_sigma_m < line->residual_sigma_m))
    return info;
  info.refined = true;
  line->normal = n;
  line->point_m = fit.point_m;
  return info;
}

}  // namespace armeye
