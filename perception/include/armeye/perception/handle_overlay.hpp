// A picture of a handle result for people (thesis figure 2.10): the reference image with the handle
// pixels tinted and the box drawn in perspective, beside a front view (looking at the door) and a
// top view (looking down) of the points around the handle with the box outline.
//
// Input: the reference image, camera, pose, organized base-frame cloud, a HandleResult and
// optionally the true box. Output: a BGR image. Pure drawing; no I/O.
#pragma once

#include <optional>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "armeye/core/camera.hpp"
#include "armeye/core/cloud.hpp"
#include "armeye/perception/handle.hpp"

namespace armeye {

/// Renders the overlay: the reference image (width W, height H) on the left, the front view
/// (top) and top view (bottom), each H/2 x H/2 pixels, on the right: a (W + H/2) x H BGR image.
/// The estimate is red, the truth (when given) green, the door line in the top view grey.
/// `image` is CV_8UC1 or CV_8UC3 of the camera's size; `points_base_m` is the cloud FindHandle
/// saw. Throws std::invalid_argument on mismatched sizes or types.
cv::Mat RenderHandleOverlay(const cv::Mat& image, const PinholeCamera& camera,
                            const Eigen::Isometry3d& T_base_camera, const cv::Mat& points_base_m,
                            const HandleResult& result,
                            const std::optional<OrientedBox>& truth = std::nullopt);

}  // namespace armeye
