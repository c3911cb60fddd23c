// Scoring an instance segmentation against ground truth (thesis 3.7.1 and 3.7.2).
//
// Inputs: two CV_16U label maps of one size (0 = background, k > 0 = object k). Outputs: per
// true object precision, recall and F1 (eqs. 3.38-3.40, pixels), the mean and maximum distance
// from the predicted to the true boundary (px), and detection precision / recall with the
// thesis' rules. Pure computation, thread-safe; throws std::invalid_argument on bad input.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

namespace armeye {

struct SegmentEvalOptions {
  /// A predicted region detects the true object it overlaps most when that overlap is at least
  /// this share of the predicted region or of the true object; otherwise it is a false positive
  /// ("a detected object region where in reality an object is not present").
  double min_overlap = 0.5;
};

struct ObjectScore {
  int truth_id = 0;
  int predicted_id = 0;  ///< 0 = not detected (false negative)
  int truth_pixels = 0;
  int predicted_pixels = 0;
  double precision = 0, recall = 0, f1 = 0;          ///< pixel scores of the detecting region
  double mean_boundary_px = 0, max_boundary_px = 0;  ///< predicted -> true boundary
};

struct SegmentationScore {
  std::vector<ObjectScore> objects;  ///< one per true object, in id order
  int true_positives = 0;            ///< true objects detected
  int false_positives = 0;           ///< predicted regions on no object, or extra parts of one
  int false_negatives = 0;           ///< true objects not detected
  double detection_precision = 0, detection_recall = 0;  ///< eqs. 3.38, 3.39 on objects
  /// Means over the detected objects (thesis tables 3.6 and 3.7 average these).
  double mean_precision = 0, mean_recall = 0, mean_f1 = 0;
  double mean_boundary_px = 0, mean_max_boundary_px = 0;
};

/// Matches predicted regions to true objects (each region to the true object it overlaps most,
/// if min_overlap holds; of several regions on one object the largest overlap is the true
/// positive and the others false positives, thesis 3.7.1) and scores the matched pairs.
SegmentationScore EvaluateSegmentation(const cv::Mat& truth, const cv::Mat& predicted,
                                       const SegmentEvalOptions& options = {});

}  // namespace armeye
