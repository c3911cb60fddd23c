// Per-pixel features of the reference view for object segmentation (thesis 3.4): appearance
// (median-filtered intensity or colour), texture (filter-bank magnitudes, 3.4.2), curvature from
// the organized depth (eigenvalue ratio, eqs. 3.26-3.29), the depth gradient used by the seeds
// (3.3), and Kittler-Illingworth's minimum-error threshold.
//
// Inputs: an 8-bit gray or BGR image, a CV_32F depth map in metres (NaN or <= 0 = unknown) of the
// same size and its pinhole camera. Outputs: cv::Mat maps of the image size (CV_32F unless
// stated). Pure computation; every function is thread-safe (no shared state) and throws
// std::invalid_argument naming the input when sizes or types are wrong.
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "armeye/core/camera.hpp"

namespace armeye {

/// Colour space of the appearance feature. Lab and HSV separate lightness from chroma (3.4.1).
enum class ColorSpace { kLab, kHsv, kGray };

struct FeatureOptions {
  int median_ksize = 5;                 ///< median filter of the appearance image (odd, >= 1)
  ColorSpace color = ColorSpace::kLab;  ///< ignored for gray images (always kGray)
  /// Texture filter bank (3.4.2): scales of the first/second Gaussian derivatives (px).
  std::vector<double> texture_sigmas_px = {3, 5, 7, 9, 15};
  int texture_orientations = 6;
  std::vector<double> log_sigmas_px = {2, 3, 4, 5, 7, 9, 12, 15};  ///< 8 Laplacian of Gaussian
  std::vector<double> gauss_sigmas_px = {3, 5, 9, 15};             ///< 4 Gaussian
  double texture_smooth_sigma_px = 8.0;  ///< large Gaussian on the response magnitudes
  double patch_norm_sigma_px = 15.0;     ///< window of the local intensity normalisation
  int curvature_half_window_px = 4;      ///< neighbourhood (2r+1)^2 of eq. 3.26
  int curvature_min_points = 12;         ///< fewer valid neighbours -> curvature unknown (0)

  bool IsValid(std::string* error) const;
  /// Number of filters in the bank: 2 * orientations * |sigmas| + |log| + |gauss|.
  int BankSize() const;
};

/// Appearance after the median filter, in `space` (3.4.1): CV_8UC3 (OpenCV 8-bit Lab or HSV)
/// or CV_8UC1 for gray input or kGray. BGR input is expected for colour.
cv::Mat ComputeAppearance(const cv::Mat& image, const FeatureOptions& options);

/// The texture filter bank (3.4.2) on the intensity: first and second derivatives of Gaussians
/// at `texture_orientations` orientations and every texture sigma (steered from separable
/// Gx, Gy, Gxx, Gxy, Gyy), Laplacians of Gaussian and Gaussians; L1-normalised kernels, local
/// (patch) intensity normalisation before filtering, Malik-Perona contrast normalisation across
/// the bank, magnitudes smoothed by a large Gaussian. Computed on an image pyramid (scale chosen
/// per sigma so each separable kernel stays short). Returns BankSize() CV_32F maps of
/// `out_size` (default: the image size).
std::vector<cv::Mat> ComputeTextureBank(const cv::Mat& image, const FeatureOptions& options,
                                        cv::Size out_size = {});

/// Projects the bank onto its `dims` leading principal components, estimated from the pixels
/// where sample_mask (CV_8U, bank size) is non-zero (at most max_samples, evenly strided).
/// Returns a CV_32FC(dims) map of the bank size. Throws std::invalid_argument when there are
/// fewer than dims + 1 samples.
cv::Mat ProjectTexture(const std::vector<cv::Mat>& bank, const cv::Mat& sample_mask, int dims = 3,
                       int max_samples = 20000);

/// Signed curvature (eqs. 3.26-3.29) from the organized points of the depth map: covariance of
/// each pixel's (2r+1)^2 window of valid points via integral images, kappa = l1 / (l1+l2+l3),
/// normal = e1 turned toward the camera, sign = sign((p_i - centroid) . n). Unknown depth or too
/// few valid neighbours -> 0 and valid_mask 0. Also returns the unit normals (CV_32FC3, camera
/// frame) when `normals` is non-null. With a `mask` (CV_8U of the depth's size) only its
/// non-zero pixels are computed (the neighbourhoods still use every valid point); the others are
/// 0 / invalid, as unknown depth.
cv::Mat ComputeCurvature(const cv::Mat& depth_m, const PinholeCamera& camera,
                         const FeatureOptions& options, cv::Mat* valid_mask = nullptr,
                         cv::Mat* normals = nullptr, const cv::Mat& mask = {});

/// Magnitude of the depth gradient (Sobel, metres per pixel, divided by the depth so the same
/// step counts the same near and far); 0 where the 3x3 window has unknown depth, and unknown
/// pixels next to known ones get the value `unknown_edge` (depth holes border objects).
cv::Mat DepthGradientMagnitude(const cv::Mat& depth_m, float unknown_edge);

/// Kittler and Illingworth's (1986) minimum-error threshold of the values where mask (CV_8U,
/// optional) is non-zero: the histogram over [lo, hi] (hi = the 99.5th percentile) is modelled as
/// two Gaussians and the threshold minimises J(t) = 1 + 2 (P1 ln s1 + P2 ln s2)
/// - 2 (P1 ln P1 + P2 ln P2). Returns hi when there are too few values.
double KittlerIllingworthThreshold(const cv::Mat& values, const cv::Mat& mask = {}, int bins = 256);

}  // namespace armeye
