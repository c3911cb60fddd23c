// Shared pieces of the one-click methods (segment_oneclick.hpp): the work window with its
// single-point seeds (thesis 4.1) and the baselines' entry points. Internal to armeye_perception.
#pragma once

#include <functional>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "armeye/perception/segment.hpp"
#include "armeye/perception/segment_oneclick.hpp"

namespace armeye::oneclick_detail {

/// The crop of the input around the seed and the single-point initialisation on it.
struct Window {
  cv::Rect rect;           ///< in the image
  cv::Size image_size;     ///< of the whole image
  SegmentInput input;      ///< the crop (camera with the principal point shifted)
  SceneFeatures features;  ///< chapter-3 features of the crop (segment_detail::Compute*)
  cv::Mat points_camera;   ///< CV_32FC3 crop, camera frame, from the median-filtered depth
  cv::Point clicked_px;    ///< the click, in the image
  cv::Point depth_px;      ///< the pixel whose depth seeds (the click unless it had none), image
  cv::Point seed_px;       ///< depth_px in the crop
  Eigen::Vector3d seed_camera_m = Eigen::Vector3d::Zero();
  cv::Mat object_seed;      ///< CV_8U crop: 255 = within object_seed_radius_m (seed's component)
  cv::Mat background_seed;  ///< CV_8U crop: 255 = the ring between the two spheres
  cv::Mat outside;          ///< CV_8U crop: 255 = beyond the outer sphere (never the object)
};

/// A plane n . p + d = 0 (unit n).
struct Plane {
  Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  double d = 0;
  bool valid = false;
};

/// RANSAC (200 hypotheses from three random points, inliers |n . p + d| < thr counted on every
/// third point) and a least-squares refit on the inliers. `accept` (may be empty) rejects
/// hypotheses (and the refit); valid = false when none was accepted. `refine_each`: every
/// hypothesis is replaced by two least-squares refits on its inliers before `accept` and the
/// count (locally optimised RANSAC), so a tilted three-point hypothesis of a large plane is judged
/// as that plane.
Plane FitPlaneRansac(const std::vector<Eigen::Vector3d>& pts, double thr, std::uint32_t seed,
                     const std::function<bool(const Plane&)>& accept = {},
                     bool refine_each = false);

/// The supporting plane inside the object seed's sphere (OneClickOptions::support_seed_gap_m):
/// CV_8U window mask (255) of the points of w.object_seed lower than band_m above `plane` and
/// farther than gap_m (in the image, at the seed point's depth) from `kept_seed`, the seed after
/// the support clip. The sphere round the top of an object lower than its radius (a pen lying on
/// the table) holds a disk of the support that the clip leaves free; the object's own low rim (a
/// rock half in the sand) lies next to its clipped seed and stays free.
cv::Mat SeedSphereSupport(const Window& w, const cv::Mat& kept_seed, const Plane& plane,
                          double band_m, double gap_m);

/// Keeps the 8-connected components of `mask` (CV_8U) that contain a pixel of `anchor`.
cv::Mat KeepAnchoredComponents(const cv::Mat& mask, const cv::Mat& anchor);

/// Bjorkman and Kragic (2010) on the window: CV_8U crop mask (255 = object). Appends one history
/// entry per iteration.
cv::Mat SegmentBk2010(const Window& w, const OneClickOptions& o,
                      std::vector<OneClickIteration>* history);

}  // namespace armeye::oneclick_detail
