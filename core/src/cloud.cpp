#include "armeye/core/cloud.hpp"

#include <cmath>

namespace armeye {

bool PointCloud::IsConsistent() const {
  const std::size_t n = xyz_m.size();
  return (rgb.empty() || rgb.size() == n) && (normal.empty() || normal.size() == n) &&
         (label.empty() || label.size() == n);
}

PointCloud OrganizedToCloud(const cv::Mat& points_m, const cv::Mat& image, const cv::Mat& labels,
                            const cv::Mat& mask) {
  CV_Assert(points_m.type() == CV_32FC3);
  CV_Assert(image.empty() || (image.size() == points_m.size() && image.depth() == CV_8U &&
                              (image.channels() == 1 || image.channels() == 3)));
  CV_Assert(labels.empty() || (labels.size() == points_m.size() && labels.type() == CV_16U));
  CV_Assert(mask.empty() || (mask.size() == points_m.size() && mask.type() == CV_8U));
  PointCloud cloud;
  for (int v = 0; v < points_m.rows; ++v) {
    const cv::Vec3f* p = points_m.ptr<cv::Vec3f>(v);
    for (int u = 0; u < points_m.cols; ++u) {
      if (!std::isfinite(p[u][0]) || !std::isfinite(p[u][1]) || !std::isfinite(p[u][2])) continue;
      if (!mask.empty() && mask.at<std::uint8_t>(v, u) == 0) continue;
      cloud.xyz_m.emplace_back(p[u][0], p[u][1], p[u][2]);
      if (!image.empty()) {
        if (image.channels() == 1) {
          const std::uint8_t g = image.at<std::uint8_t>(v, u);
          cloud.rgb.push_back({g, g, g});
        } else {
          const cv::Vec3b bgr = image.at<cv::Vec3b>(v, u);
          cloud.rgb.push_back({bgr[2], bgr[1], bgr[0]});
        }
      }
      if (!labels.empty()) cloud.label.push_back(labels.at<std::uint16_t>(v, u));
    }
  }
  return cloud;
}

std::array<Eigen::Vector3d, 8> OrientedBox::Corners() const {
  std::array<Eigen::Vector3d, 8> corners;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d s((i & 1) ? 0.5 : -0.5, (i & 2) ? 0.5 : -0.5, (i & 4) ? 0.5 : -0.5);
    corners[static_cast<std::size_t>(i)] = center_m + axes.transpose() * s.cwiseProduct(size_m);
  }
  return corners;
}

bool OrientedBox::Contains(const Eigen::Vector3d& p, double margin_m) const {
  const Eigen::Vector3d local = axes * (p - center_m);
  return (local.cwiseAbs() - (0.5 * size_m).array().matrix()).maxCoeff() <= margin_m;
}

}  // namespace armeye
