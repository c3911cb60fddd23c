#include "armeye/perception/handle_overlay.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <vector>

#include <opencv2/imgproc.hpp>

namespace armeye {
namespace {

const cv::Scalar kEstimate(40, 40, 235);
const cv::Scalar kTruth(60, 200, 60);
const cv::Scalar kDoor(150, 150, 150);

// The 12 edges of a box as corner index pairs (Corners(): bit 0 = axis 0, bit 1 = axis 1, ...).
constexpr int kEdges[12][2] = {{0, 1}, {2, 3}, {4, 5}, {6, 7}, {0, 2}, {1, 3},
                               {4, 6}, {5, 7}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};

void DrawBoxInImage(cv::Mat& img, const PinholeCamera& camera,
                    const Eigen::Isometry3d& T_base_camera, const OrientedBox& box,
                    const cv::Scalar& color) {
  const auto corners = box.Corners();
  const Eigen::Isometry3d T_camera_base = T_base_camera.inverse();
  for (const auto& e : kEdges) {
    // Sampled so that distortion bends the edge as the camera sees it.
    std::vector<cv::Point> line;
    for (int s = 0; s <= 16; ++s) {
      const Eigen::Vector3d p =
          corners[static_cast<std::size_t>(e[0])] +
          (corners[static_cast<std::size_t>(e[1])] - corners[static_cast<std::size_t>(e[0])]) *
              (s / 16.0);
      Eigen::Vector2d uv;
      if (!camera.Project(T_camera_base * p, &uv)) continue;
      line.emplace_back(cvRound(uv.x()), cvRound(uv.y()));
    }
    if (line.size() >= 2) cv::polylines(img, line, false, color, 2, cv::LINE_AA);
  }
}

// Orthographic panel: maps (horizontal, vertical) metres to pixels, vertical increasing upward.
struct Panel {
  cv::Mat img;
  double h0 = 0, v0 = 0, px_per_m = 1;
  cv::Point ToPixel(double h, double v) const {
    return {static_cast<int>(std::floor((h - h0) * px_per_m)),
            img.rows - 1 - static_cast<int>(std::floor((v - v0) * px_per_m))};
  }
};

void DrawOutline(Panel& panel, const std::vector<Eigen::Vector2d>& pts, const cv::Scalar& color) {
  std::vector<cv::Point> px, hull;
  for (const Eigen::Vector2d& p : pts) px.push_back(panel.ToPixel(p.x(), p.y()));
  cv::convexHull(px, hull);
  cv::polylines(panel.img, hull, true, color, 2, cv::LINE_AA);
}

}  // namespace

cv::Mat RenderHandleOverlay(const cv::Mat& image, const PinholeCamera& camera,
                            const Eigen::Isometry3d& T_base_camera, const cv::Mat& points_base_m,
                            const HandleResult& result, const std::optional<OrientedBox>& truth) {
  if (image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3))
    throw std::invalid_argument("RenderHandleOverlay: the image must be 8-bit gray or BGR");
  if (image.size() != camera.size() || points_base_m.type() != CV_32FC3 ||
      points_base_m.size() != image.size())
    throw std::invalid_argument(
        "RenderHandleOverlay: image, camera and cloud must have the same size");
  const bool have_mask = !result.handle_mask.empty();
  if (have_mask &&
      (result.handle_mask.size() != image.size() || result.handle_mask.type() != CV_8U))
    throw std::invalid_argument("RenderHandleOverlay: the handle mask does not match the image");

  cv::Mat left;
  if (image.channels() == 1) {
    cv::cvtColor(image, left, cv::COLOR_GRAY2BGR);
  } else {
    left = image.clone();
  }
  const cv::Mat gray_source = left.clone();
  if (have_mask) {
    cv::Mat tinted = left.clone();
    tinted.setTo(kEstimate, result.handle_mask);
    cv::addWeighted(left, 0.55, tinted, 0.45, 0.0, left);
  }
  if (truth) DrawBoxInImage(left, camera, T_base_camera, *truth, kTruth);
  if (result.found()) DrawBoxInImage(left, camera, T_base_camera, result.box, kEstimate);
  char text[160];
  std::snprintf(text, sizeof text, "%s  %d pts", ToString(result.status), result.n_points);
  cv::putText(left, text, {8, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {0, 0, 0}, 3, cv::LINE_AA);
  cv::putText(left, text, {8, 22}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {255, 255, 255}, 1, cv::LINE_AA);

  const int side = std::max(16, image.rows / 2);
  Panel front, top;
  front.img = cv::Mat(side, side, CV_8UC3, cv::Scalar(30, 30, 30));
  top.img = cv::Mat(image.rows - side, side, CV_8UC3, cv::Scalar(30, 30, 30));
  const Eigen::Vector3d n = result.door_normal_base;
  std::vector<const OrientedBox*> boxes;
  if (result.found()) boxes.push_back(&result.box);
  if (truth) boxes.push_back(&*truth);
  if (n.norm() > 0.5 && !boxes.empty()) {
    // Door frame: across (right as seen from the camera), up, normal (toward the camera).
    const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d across = up.cross(n).normalized();
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
    for (const OrientedBox* b : boxes)
      for (const Eigen::Vector3d& c : b->Corners()) {
        const Eigen::Vector3d q(across.dot(c), up.dot(c), n.dot(c));
        lo = lo.cwiseMin(q);
        hi = hi.cwiseMax(q);
      }
    const Eigen::Vector3d mid = 0.5 * (lo + hi);
    const double half = 0.8 * std::max(hi.x() - lo.x(), hi.y() - lo.y()) + 0.01;
    front.h0 = mid.x() - half;
    front.v0 = mid.y() - half;
    front.px_per_m = side / (2.0 * half);
    top.h0 = front.h0;
    top.px_per_m = front.px_per_m;
    top.v0 = result.door_offset_m - 0.2 * top.img.rows / top.px_per_m;

    cv::Mat zf(front.img.size(), CV_32F, cv::Scalar(-std::numeric_limits<float>::infinity()));
    cv::Mat zt(top.img.size(), CV_32F, cv::Scalar(-std::numeric_limits<float>::infinity()));
    const double vmargin = 0.25 * (hi.y() - lo.y()) + 0.005;
    for (int r = 0; r < points_base_m.rows; ++r) {
      const cv::Vec3f* p = points_base_m.ptr<cv::Vec3f>(r);
      for (int c = 0; c < points_base_m.cols; ++c) {
        if (!std::isfinite(p[c][0]) || !std::isfinite(p[c][1]) || !std::isfinite(p[c][2])) continue;
        const Eigen::Vector3d q(p[c][0], p[c][1], p[c][2]);
        const double a = across.dot(q), u = q.z(), w = n.dot(q);
        cv::Vec3b color = gray_source.at<cv::Vec3b>(r, c);
        if (have_mask && result.handle_mask.at<std::uint8_t>(r, c))
          color = cv::Vec3b(static_cast<std::uint8_t>(color[0] / 2),
                            static_cast<std::uint8_t>(color[1] / 2),
                            static_cast<std::uint8_t>(128 + color[2] / 2));
        const cv::Point pf = front.ToPixel(a, u);
        if (pf.inside({0, 0, front.img.cols, front.img.rows}) && w > zf.at<float>(pf)) {
          zf.at<float>(pf) = static_cast<float>(w);
          front.img.at<cv::Vec3b>(pf) = color;
        }
        if (u < lo.y() - vmargin || u > hi.y() + vmargin) continue;
        const cv::Point pt = top.ToPixel(a, w);
        if (pt.inside({0, 0, top.img.cols, top.img.rows}) && u > zt.at<float>(pt)) {
          zt.at<float>(pt) = static_cast<float>(u);
          top.img.at<cv::Vec3b>(pt) = color;
        }
      }
    }
    const int door_row = top.ToPixel(0, result.door_offset_m).y;
    cv::line(top.img, {0, door_row}, {top.img.cols - 1, door_row}, kDoor, 1);
    auto outline = [&](const OrientedBox& b, const cv::Scalar& color) {
      std::vector<Eigen::Vector2d> f, t;
      for (const Eigen::Vector3d& c : b.Corners()) {
        f.emplace_back(across.dot(c), c.z());
        t.emplace_back(across.dot(c), n.dot(c));
      }
      DrawOutline(front, f, color);
      DrawOutline(top, t, color);
    };
    if (truth) outline(*truth, kTruth);
    if (result.found()) outline(result.box, kEstimate);
    char scale[64];
    std::snprintf(scale, sizeof scale, "%.0f mm", 2000.0 * half);
    cv::putText(front.img, scale, {6, side - 8}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {220, 220, 220}, 1,
                cv::LINE_AA);
  }
  cv::putText(front.img, "front", {6, 16}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {220, 220, 220}, 1,
              cv::LINE_AA);
  cv::putText(top.img, "top", {6, 16}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {220, 220, 220}, 1,
              cv::LINE_AA);
  cv::Mat right;
  cv::vconcat(front.img, top.img, right);
  cv::Mat out;
  cv::hconcat(left, right, out);
  return out;
}

}  // namespace armeye
