// Pinhole camera model with OpenCV's distortion, and depth maps turned into points.
//
// Conventions (SCAN_FORMAT.md): camera frame x right, y down, z forward, metres; pixel (u, v)
// with u right, v down, (0, 0) the centre of the top-left pixel; depth is z in the camera frame,
// not the ray length. In memory a depth map is CV_32F in metres with NaN (or <= 0) = unknown.
#pragma once

#include <array>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

namespace armeye {

/// Intrinsics plus OpenCV's five distortion coefficients (k1, k2, p1, p2, k3).
struct PinholeCamera {
  int width = 0;
  int height = 0;
  double fx = 0.0;
  double fy = 0.0;
  double cx = 0.0;
  double cy = 0.0;
  std::array<double, 5> distortion{};  ///< k1, k2, p1, p2, k3 (OpenCV order)

  /// False (with a sentence in *error) for non-positive size or focal length, or non-finite values.
  bool IsValid(std::string* error) const;
  bool HasDistortion() const;
  cv::Matx33d K() const;
  Eigen::Matrix3d KEigen() const;
  cv::Size size() const { return {width, height}; }

  /// Projects a camera-frame point to a (distorted) pixel, eq. 2.1 plus the distortion model.
  /// Returns false when the point is not in front of the camera (z <= 0).
  bool Project(const Eigen::Vector3d& p_camera_m, Eigen::Vector2d* uv_px) const;

  /// The ray through a (distorted) pixel, scaled so that z = 1.
  Eigen::Vector3d UnprojectRay(const Eigen::Vector2d& uv_px) const;

  /// The camera-frame point seen at a (distorted) pixel at depth z = depth_m.
  Eigen::Vector3d Unproject(const Eigen::Vector2d& uv_px, double depth_m) const;

  /// Ideal pinhole pixel of a distorted pixel (iterative inverse, as cv::undistortPoints).
  Eigen::Vector2d UndistortPixel(const Eigen::Vector2d& uv_px) const;

  /// Distorted pixel of an ideal pinhole pixel.
  Eigen::Vector2d DistortPixel(const Eigen::Vector2d& uv_ideal_px) const;

  /// The image resampled onto the same K without distortion (a copy when there is none).
  cv::Mat UndistortImage(const cv::Mat& image) const;

  /// This camera with the distortion removed: the camera of UndistortImage's output.
  PinholeCamera Undistorted() const;

  /// This camera for an image resized by `scale` (pyramids): pixel centres stay consistent.
  PinholeCamera Scaled(double scale) const;
};

/// Organized points (CV_32FC3, camera frame, metres) from a CV_32F depth map of the camera's size;
/// NaN points where the depth is unknown (NaN, <= 0 or infinite). Honours distortion.
cv::Mat DepthToPointsCamera(const cv::Mat& depth_m, const PinholeCamera& camera);

/// Organized points in the base frame: p_B = c_B + R_BC p_C (eq. 2.6).
cv::Mat DepthToPointsBase(const cv::Mat& depth_m, const PinholeCamera& camera,
                          const Eigen::Isometry3d& T_base_camera);

/// True for a depth value that stands for a measurement.
inline bool IsValidDepth(float depth_m) {
  return depth_m > 0.0f && depth_m < 1e30f;
}

}  // namespace armeye
