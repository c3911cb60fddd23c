// An unorganized point cloud with optional per-point attributes, and oriented boxes.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace armeye {

/// Points in one frame (which one is the caller's contract, usually the base frame).
/// Each attribute vector is either empty or as long as xyz.
struct PointCloud {
  std::vector<Eigen::Vector3f> xyz_m;
  std::vector<std::array<std::uint8_t, 3>> rgb;  ///< 0-255, red first
  std::vector<Eigen::Vector3f> normal;           ///< unit vectors
  std::vector<std::uint32_t> label;

  std::size_t size() const { return xyz_m.size(); }
  bool empty() const { return xyz_m.empty(); }
  /// True when every non-empty attribute has one entry per point.
  bool IsConsistent() const;
};

/// The finite points of an organized CV_32FC3 cloud, with the colour of `image` (8-bit gray or
/// BGR, same size; may be empty) and, when `labels` (CV_16U, same size) is given, labels.
/// When mask (CV_8U) is given only its non-zero pixels are taken.
PointCloud OrganizedToCloud(const cv::Mat& points_m, const cv::Mat& image = {},
                            const cv::Mat& labels = {}, const cv::Mat& mask = {});

/// An oriented box: the handle box of thesis 2.3 and the object boxes of chapter 3.
/// For a door handle, axes rows are (long axis, second axis, door normal toward the camera).
struct OrientedBox {
  Eigen::Vector3d center_m = Eigen::Vector3d::Zero();
  Eigen::Matrix3d axes = Eigen::Matrix3d::Identity();  ///< rows are unit axes, right-handed
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();    ///< full extents along each axis

  /// The 8 corners, in the frame of center_m.
  std::array<Eigen::Vector3d, 8> Corners() const;
  bool Contains(const Eigen::Vector3d& p_m, double margin_m = 0.0) const;
  double Volume() const { return size_m.prod(); }
};

}  // namespace armeye
