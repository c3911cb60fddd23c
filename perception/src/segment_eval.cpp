#include "armeye/perception/segment_eval.hpp"

#include <algorithm>
#include <map>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace armeye {
namespace {

// Pixels of the mask with a 4-neighbour outside it (or on the image border).
cv::Mat Boundary(const cv::Mat& mask) {
  cv::Mat eroded;
  cv::erode(mask, eroded, cv::getStructuringElement(cv::MORPH_CROSS, cv::Size(3, 3)),
            cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  return mask & ~eroded;
}

}  // namespace

SegmentationScore EvaluateSegmentation(const cv::Mat& truth, const cv::Mat& predicted,
                                       const SegmentEvalOptions& options) {
  if (truth.empty() || truth.type() != CV_16U || predicted.type() != CV_16U ||
      truth.size() != predicted.size()) {
    throw std::invalid_argument("eval segment: label maps must be CV_16U of one size");
  }
  std::map<int, int> t_count, p_count;
  std::map<std::pair<int, int>, int> overlap;  // (truth, predicted) -> pixels
  for (int y = 0; y < truth.rows; ++y) {
    const std::uint16_t* t = truth.ptr<std::uint16_t>(y);
    const std::uint16_t* p = predicted.ptr<std::uint16_t>(y);
    for (int x = 0; x < truth.cols; ++x) {
      if (t[x]) ++t_count[t[x]];
      if (p[x]) ++p_count[p[x]];
      if (t[x] && p[x]) ++overlap[{t[x], p[x]}];
    }
  }
  // Each predicted region -> the true object it overlaps most.
  std::map<int, std::vector<std::pair<int, int>>> claims;  // truth -> (overlap, predicted)
  SegmentationScore s;
  for (const auto& [pid, pn] : p_count) {
    int best_t = 0, best_o = 0;
    for (const auto& [tid, tn] : t_count) {
      const auto it = overlap.find({tid, pid});
      if (it != overlap.end() && it->second > best_o) {
        best_o = it->second;
        best_t = tid;
      }
    }
    const bool detects = best_t != 0 && (best_o >= options.min_overlap * pn ||
                                         best_o >= options.min_overlap * t_count[best_t]);
    if (detects) {
      claims[best_t].emplace_back(best_o, pid);
    } else {
      ++s.false_positives;
    }
  }
  for (const auto& [tid, tn] : t_count) {
    ObjectScore o;
    o.truth_id = tid;
    o.truth_pixels = tn;
    auto it = claims.find(tid);
    if (it == claims.end()) {
      ++s.false_negatives;
      s.objects.push_back(o);
      continue;
    }
    auto& c = it->second;
    std::sort(c.begin(), c.end(), std::greater<>());
    s.false_positives += static_cast<int>(c.size()) - 1;  // extra parts of one object
    ++s.true_positives;
    o.predicted_id = c.front().second;
    o.predicted_pixels = p_count[o.predicted_id];
    const double tp = c.front().first;
    o.precision = tp / o.predicted_pixels;                         // eq. 3.38 on pixels
    o.recall = tp / tn;                                            // eq. 3.39
    o.f1 = 2 * o.precision * o.recall / (o.precision + o.recall);  // eq. 3.40
    // Boundary distances: from each predicted boundary pixel to the nearest true boundary pixel.
    const cv::Mat tb = Boundary(truth == tid);
    const cv::Mat pb = Boundary(predicted == o.predicted_id);
    cv::Mat dist;
    cv::distanceTransform(tb == 0, dist, cv::DIST_L2, cv::DIST_MASK_PRECISE);
    double sum = 0, mx = 0;
    int n = 0;
    for (int y = 0; y < pb.rows; ++y) {
      const std::uint8_t* b = pb.ptr<std::uint8_t>(y);
      const float* d = dist.ptr<float>(y);
      for (int x = 0; x < pb.cols; ++x) {
        if (!b[x]) continue;
        sum += d[x];
        mx = std::max(mx, static_cast<double>(d[x]));
        ++n;
      }
    }
    o.mean_boundary_px = n ? sum / n : 0.0;
    o.max_boundary_px = mx;
    s.objects.push_back(o);
  }
  const int detected = s.true_positives;
  s.detection_precision = detected + s.false_positives
                              ? static_cast<double>(detected) / (detected + s.false_positives)
                              : (t_count.empty() ? 1.0 : 0.0);
  s.detection_recall = t_count.empty() ? 1.0 : static_cast<double>(detected) / t_count.size();
  for (const ObjectScore& o : s.objects) {
    if (!o.predicted_id) continue;
    s.mean_precision += o.precision;
    s.mean_recall += o.recall;
    s.mean_f1 += o.f1;
    s.mean_boundary_px += o.mean_boundary_px;
    s.mean_max_boundary_px += o.max_boundary_px;
  }
  if (detected) {
    s.mean_precision /= detected;
    s.mean_recall /= detected;
    s.mean_f1 /= detected;
    s.mean_boundary_px /= detected;
    s.mean_max_boundary_px /= detected;
  }
  return s;
}

}  // namespace armeye
