#include "armeye/core/camera.hpp"

#include <cmath>
#include <limits>
#include <sstream>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace armeye {

bool PinholeCamera::IsValid(std::string* error) const {
  std::ostringstream why;
  if (width <= 0 || height <= 0) {
    why << "image size must be positive, got " << width << "x" << height;
  } else if (!(fx > 0.0) || !(fy > 0.0) || !std::isfinite(fx) || !std::isfinite(fy)) {
    why << "focal length must be positive, got fx=" << fx << " fy=" << fy;
  } else if (!std::isfinite(cx) || !std::isfinite(cy)) {
    why << "principal point must be finite";
  } else {
    for (double d : distortion) {
      if (!std::isfinite(d)) {
        why << "distortion coefficients must be finite";
        break;
      }
    }
  }
  if (why.str().empty()) return true;
  if (error) *error = why.str();
  return false;
}

bool PinholeCamera::HasDistortion() const {
  for (double d : distortion)
    if (d != 0.0) return true;
  return false;
}

cv::Matx33d PinholeCamera::K() const {
  return {fx, 0, cx, 0, fy, cy, 0, 0, 1};
}

Eigen::Matrix3d PinholeCamera::KEigen() const {
  Eigen::Matrix3d k;
  k << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return k;
}

namespace {
// OpenCV's model on normalized coordinates (x, y) -> distorted normalized coordinates.
Eigen::Vector2d DistortNormalized(const std::array<double, 5>& d, const Eigen::Vector2d& xy) {
  const double x = xy.x(), y = xy.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + d[0] * r2 + d[1] * r2 * r2 + d[4] * r2 * r2 * r2;
  const double xd = x * radial + 2.0 * d[2] * x * y + d[3] * (r2 + 2.0 * x * x);
  const double yd = y * radial + d[2] * (r2 + 2.0 * y * y) + 2.0 * d[3] * x * y;
  return {xd, yd};
}
}  // namespace

bool PinholeCamera::Project(const Eigen::Vector3d& p, Eigen::Vector2d* uv) const {
  if (!(p.z() > 0.0)) return false;
  Eigen::Vector2d xy(p.x() / p.z(), p.y() / p.z());
  if (HasDistortion()) xy = DistortNormalized(distortion, xy);
  *uv = {fx * xy.x() + cx, fy * xy.y() + cy};
  return true;
}

Eigen::Vector2d PinholeCamera::UndistortPixel(const Eigen::Vector2d& uv) const {
  if (!HasDistortion()) return uv;
  const Eigen::Vector2d xd((uv.x() - cx) / fx, (uv.y() - cy) / fy);
  // Fixed-point iteration as cv::undistortPoints, refined by a few Newton-free corrections.
  Eigen::Vector2d xy = xd;
  for (int it = 0; it < 20; ++it) {
    const Eigen::Vector2d err = DistortNormalized(distortion, xy) - xd;
    if (err.squaredNorm() < 1e-24) break;
    xy -= err;
  }
  return {fx * xy.x() + cx, fy * xy.y() + cy};
}

Eigen::Vector2d PinholeCamera::DistortPixel(const Eigen::Vector2d& uv_ideal) const {
  if (!HasDistortion()) return uv_ideal;
  const Eigen::Vector2d xy((uv_ideal.x() - cx) / fx, (uv_ideal.y() - cy) / fy);
  const Eigen::Vector2d xd = DistortNormalized(distortion, xy);
  return {fx * xd.x() + cx, fy * xd.y() + cy};
}

Eigen::Vector3d PinholeCamera::UnprojectRay(const Eigen::Vector2d& uv) const {
  const Eigen::Vector2d ideal = UndistortPixel(uv);
  return {(ideal.x() - cx) / fx, (ideal.y() - cy) / fy, 1.0};
}

Eigen::Vector3d PinholeCamera::Unproject(const Eigen::Vector2d& uv, double depth_m) const {
  return UnprojectRay(uv) * depth_m;
}

cv::Mat PinholeCamera::UndistortImage(const cv::Mat& image) const {
  if (!HasDistortion()) return image.clone();
  cv::Mat out;
  cv::undistort(image, out, cv::Mat(K()),
                cv::Mat(1, 5, CV_64F, const_cast<double*>(distortion.data())));
  return out;
}

PinholeCamera PinholeCamera::Undistorted() const {
  PinholeCamera c = *this;
  c.distortion = {};
  return c;
}

PinholeCamera PinholeCamera::Scaled(double scale) const {
  PinholeCamera c = *this;
  c.width = static_cast<int>(std::lround(width * scale));
  c.height = static_cast<int>(std::lround(height * scale));
  c.fx = fx * scale;
  c.fy = fy * scale;
  // Pixel centres: u' + 0.5 = (u + 0.5) * scale.
  c.cx = (cx + 0.5) * scale - 0.5;
  c.cy = (cy + 0.5) * scale - 0.5;
  return c;
}

cv::Mat DepthToPointsCamera(const cv::Mat& depth_m, const PinholeCamera& camera) {
  CV_Assert(depth_m.type() == CV_32F && depth_m.cols == camera.width &&
            depth_m.rows == camera.height);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  cv::Mat points(depth_m.size(), CV_32FC3);
  const bool distorted = camera.HasDistortion();
  for (int v = 0; v < depth_m.rows; ++v) {
    const float* d = depth_m.ptr<float>(v);
    cv::Vec3f* p = points.ptr<cv::Vec3f>(v);
    for (int u = 0; u < depth_m.cols; ++u) {
      const float z = d[u];
      if (!IsValidDepth(z)) {
        p[u] = {nan, nan, nan};
        continue;
      }
      if (distorted) {
        const Eigen::Vector3d q = camera.Unproject({u, v}, z);
        p[u] = {static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z())};
      } else {
        p[u] = {static_cast<float>((u - camera.cx) / camera.fx * z),
                static_cast<float>((v - camera.cy) / camera.fy * z), z};
      }
    }
  }
  return points;
}

cv::Mat DepthToPointsBase(const cv::Mat& depth_m, const PinholeCamera& camera,
                          const Eigen::Isometry3d& T_base_camera) {
  cv::Mat points = DepthToPointsCamera(depth_m, camera);
  const Eigen::Matrix3f R = T_base_camera.linear().cast<float>();
  const Eigen::Vector3f c = T_base_camera.translation().cast<float>();
  for (int v = 0; v < points.rows; ++v) {
    cv::Vec3f* p = points.ptr<cv::Vec3f>(v);
    for (int u = 0; u < points.cols; ++u) {
      if (std::isnan(p[u][0])) continue;
      const Eigen::Vector3f pb = c + R * Eigen::Vector3f(p[u][0], p[u][1], p[u][2]);  // eq. 2.6
      p[u] = {pb.x(), pb.y(), pb.z()};
    }
  }
  return points;
}

}  // namespace armeye
