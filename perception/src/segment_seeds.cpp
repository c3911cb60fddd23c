#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "armeye/perception/segment.hpp"

namespace armeye {

SeedResult DetectSeeds(const cv::Mat& depth_gradient, const cv::Mat& curvature,
                       const cv::Mat& depth_valid, const SegmentParams& params) {
  if (depth_gradient.type() != CV_32F || curvature.type() != CV_32F ||
      depth_valid.type() != CV_8U || depth_gradient.size() != curvature.size() ||
      depth_valid.size() != curvature.size() || curvature.empty()) {
    throw std::invalid_argument(
        "seeds: depth gradient, curvature (CV_32F) and validity (CV_8U) must share one size");
  }
  std::string error;
  if (!params.IsValid(&error)) throw std::invalid_argument(error);
  const cv::Size size = curvature.size();
  SeedResult r;
  // Negative curvature magnitude, eq. 3.32.
  cv::Mat neg = cv::max(-curvature, 0.0);
  cv::Mat neg_mask = (neg > 0) & depth_valid;
  r.depth_gradient_threshold =
      std::max(KittlerIllingworthThreshold(depth_gradient, depth_valid), params.min_depth_gradient);
  r.curvature_threshold =
      std::max(KittlerIllingworthThreshold(neg, neg_mask), params.min_neg_curvature);
  r.boundary = (depth_gradient > r.depth_gradient_threshold) | (neg > r.curvature_threshold);
  if (params.min_boundary_px > 0) {  // drop specks of depth noise
    cv::Mat cc, st, ce;
    const int nb = cv::connectedComponentsWithStats(r.boundary, cc, st, ce, 8, CV_32S);
    std::vector<std::uint8_t> small(static_cast<std::size_t>(nb), 0);
    for (int c = 1; c < nb; ++c) {
      small[static_cast<std::size_t>(c)] = st.at<int>(c, cv::CC_STAT_AREA) < params.min_boundary_px;
    }
    for (int y = 0; y < size.height; ++y) {
      const int* l = cc.ptr<int>(y);
      std::uint8_t* b = r.boundary.ptr<std::uint8_t>(y);
      for (int x = 0; x < size.width; ++x) {
        if (small[static_cast<std::size_t>(l[x])]) b[x] = 0;
      }
    }
  }
  cv::Mat closed = r.boundary | (depth_valid == 0);
  if (params.boundary_dilate_px > 0) {
    const int k = 2 * static_cast<int>(std::ceil(params.boundary_dilate_px)) + 1;
    cv::dilate(closed, closed, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(k, k)));
  }
  // Regions enclosed by the boundaries, filtered by size.
  cv::Mat labels, stats, centroids;
  const cv::Mat inside = closed == 0;
  const int n = cv::connectedComponentsWithStats(inside, labels, stats, centroids, 4, CV_32S);
  const double max_area = params.max_seed_fraction * static_cast<double>(size.area());
  std::vector<int> new_id(static_cast<std::size_t>(n), 0);
  int next = 0;
  for (int c = 1; c < n; ++c) {
    const int area = stats.at<int>(c, cv::CC_STAT_AREA);
    if (area >= params.min_seed_px && area <= max_area)
      new_id[static_cast<std::size_t>(c)] = ++next;
  }
  cv::Mat seed_mask(size, CV_8U, cv::Scalar(0));
  r.seeds = cv::Mat(size, CV_16U, cv::Scalar(0));
  for (int y = 0; y < size.height; ++y) {
    const int* l = labels.ptr<int>(y);
    std::uint16_t* s = r.seeds.ptr<std::uint16_t>(y);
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
    r.seeds.setTo(0, eroded == 0);
  }
  // Background: outside every seed's dilated contour (distance to the nearest seed > band).
  cv::Mat dist;
  cv::distanceTransform(seed_mask == 0, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  r.seeds.setTo(kBackgroundSeed, dist > params.band_px);
  // Seeds that vanished in the erosion are dropped; renumber 1..N.
  std::vector<int> count(static_cast<std::size_t>(next + 1), 0);
  for (int y = 0; y < size.height; ++y) {
    const std::uint16_t* s = r.seeds.ptr<std::uint16_t>(y);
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
    std::uint16_t* s = r.seeds.ptr<std::uint16_t>(y);
    for (int x = 0; x < size.width; ++x) {
      if (s[x] != 0 && s[x] != kBackgroundSeed) s[x] = remap[s[x]];
    }
  }
  r.objects = final_id;
  return r;
}

}  // namespace armeye
