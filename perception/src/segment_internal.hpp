// Region models of the chapter-3 unary term (3.4): colour / intensity histograms and Gaussian
// mixtures fitted by EM. Internal to armeye_perception.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "armeye/perception/segment.hpp"

namespace armeye::segment_detail {

/// CV_8U mask (255) of the pixels of a CV_32F depth image whose value IsValidDepth.
cv::Mat ValidDepthMask(const cv::Mat& depth_m);

/// A normalised histogram of 8-bit appearance vectors (1 or 3 channels), eq. 3.25.
class AppearanceHistogram {
 public:
  AppearanceHistogram(int channels, int bins_per_channel, double prior);
  void Add(const std::uint8_t* px);
  /// Call after the last Add: turns counts into -ln probabilities.
  void Finish();
  float NegLog(const std::uint8_t* px) const { return neg_log_[Bin(px)]; }

 private:
  std::size_t Bin(const std::uint8_t* px) const;
  int channels_, bins_;
  double prior_;
  double total_ = 0;
  std::vector<double> counts_;
  std::vector<float> neg_log_;
};

/// A Gaussian mixture with full covariances in d <= 4 dimensions.
class Gmm {
 public:
  /// Fits K components to the n x d samples (row-major) by k-means++ seeding and EM. Degenerate
  /// covariances are regularised; K is reduced when there are few samples.
  void Fit(const std::vector<float>& samples, int d, int components, int iterations,
           std::uint32_t seed);
  /// -ln p(x); +large when the model is empty.
  float NegLogLikelihood(const float* x) const;
  int components() const { return static_cast<int>(weights_.size()); }

 private:
  int d_ = 0;
  std::vector<double> weights_;
  std::vector<Eigen::Vector4d> means_;
  std::vector<Eigen::Matrix4d> inv_cov_;
  std::vector<double> log_norm_;  // ln(w / sqrt((2 pi)^d det))
};

}  // namespace armeye::segment_detail

namespace armeye::segment_detail {

/// The seed-independent features of SceneFeatures (appearance, median-filtered depth, curvature
/// and least-squares normals, depth gradient, points in the base frame); validates the input and
/// the parameters (std::invalid_argument). Appends stage timings when `timings` is non-null.
/// `curvature_mask` (CV_8U, image size; empty = all): the pixels whose curvature and normal are
/// computed (ComputeCurvature's mask).
void ComputeBaseFeatures(const SegmentInput& input, const SegmentParams& params, SceneFeatures* f,
                         std::vector<std::pair<std::string, double>>* timings,
                         const cv::Mat& curvature_mask = {});

/// SceneFeatures::texture: the bank on a grid `downsample` times coarser than the image (2 = half
/// resolution) projected on the leading principal components of the pixels where sample_mask
/// (CV_8U, image size; empty = all) is non-zero (at most `pca_samples` of them, evenly strided),
/// then resized to the image.
void ComputeTextureFeature(const cv::Mat& image, const SegmentParams& params,
                           const cv::Mat& sample_mask, SceneFeatures* f,
                           std::vector<std::pair<std::string, double>>* timings, int downsample = 2,
                           int pca_samples = 20000);

/// Scatter matrix sum (p - mean)(p - mean)^T of non-empty `points`; their mean in *mean.
inline Eigen::Matrix3d Scatter(const std::vector<Eigen::Vector3d>& points, Eigen::Vector3d* mean) {
  *mean = Eigen::Vector3d::Zero();
  for (const auto& p : points) *mean += p;
  *mean /= static_cast<double>(points.size());
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& p : points) C += (p - *mean) * (p - *mean).transpose();
  return C;
}

/// PCA box of points (extents from the 1st to the 99th percentile along each axis).
OrientedBox PcaBox(const std::vector<Eigen::Vector3d>& points);

/// |q_i - q_j| of the n-links in directions 4..7 of maxflow_grid.hpp (eqs. 3.30, 4.4).
inline constexpr float kEdgeLengthPx[4] = {1.0f, 1.41421356f, 1.0f, 1.41421356f};

/// The t-links of eq. 3.34 (source = object) once the n-links are in `g`: a free pixel (hard 0)
/// gets cost_background - m to the source and cost_object - m to the sink, m = min of the two;
/// hard 1 (object) / 2 (background) gets K = 1 + the largest sum of a pixel's n-links on its
/// side, which no cut can pay. hard, cost_object, cost_background: g's size (CV_8U, CV_32F).
/// Returns the sum of the free pixels' m: the part of the energy every labelling pays, so the
/// energy of the cut is the max-flow value plus it.
double SetTerminalLinks(const cv::Mat& hard, const cv::Mat& cost_object,
                        const cv::Mat& cost_background, GridGraph8<float>* g);

/// Models, hard constraints and pairwise distances of one seed (3.4, 3.5).
ObjectProblem BuildObjectProblem(const SceneFeatures& features, const SeedResult& seeds,
                                 int seed_id, const SegmentParams& params);

}  // namespace armeye::segment_detail
