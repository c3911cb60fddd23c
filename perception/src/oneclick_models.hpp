// Region models of the chapter-4 unary term: binned Gaussian kernel density estimates (thesis 4.2,
// appendix B) and the ellipsoid likelihoods of eqs. 4.6 and 4.7. Internal to armeye_perception.
#pragma once

#include <vector>

#include "armeye/perception/ellipsoid.hpp"

namespace armeye::oneclick_detail {

/// A Gaussian kernel density estimate in 1 to 3 dimensions, evaluated on a regular grid: samples
/// are binned, the histogram is convolved with a separable Gaussian (sigma in bins), normalised,
/// and mixed with 1 % of the uniform density so no value has probability 0. Values outside
/// [lo, hi] are clamped to the edge bins. Same ranges for the object and background models make
/// their -ln ratio the LLR of eq. 4.3 (the bin volume cancels).
class BinnedKde {
 public:
  BinnedKde(int dims, int bins, const float* lo, const float* hi);
  void Add(const float* x);
  /// The bin of x (row-major over the dimensions; the same for every model of these ranges).
  std::size_t Index(const float* x) const;
  void AddBin(std::size_t bin) {
    counts_[bin] += 1.0;
    n_ += 1.0;
  }
  /// After the last Add: smoothing, normalisation, -ln.
  void Finish(double sigma_bins);
  float NegLog(const float* x) const { return neg_log_[Index(x)]; }
  float NegLogBin(std::size_t bin) const { return neg_log_[bin]; }
  int samples() const { return static_cast<int>(n_); }

 private:
  int dims_, bins_;
  float lo_[3] = {0, 0, 0}, scale_[3] = {1, 1, 1};
  double n_ = 0;
  std::vector<double> counts_;
  std::vector<float> neg_log_;
};

/// The ellipsoid model of 4.3 for one set of object points: algebraic distances F (eq. 4.5) with
/// the sign convention (negative inside; flipped when most scene points come out negative),
/// sigma_al from the object points outside, the object likelihood of eq. 4.6 (uniform 0.5 /
/// |min F| inside, half-Gaussian outside) and the background's uniform likelihood of eq. 4.7.
struct EllipsoidModel {
  bool valid = false;
  Ellipsoid ellipsoid;
  double sign = 1.0;  ///< applied to Ellipsoid::Algebraic
  double sigma_al = 0.0;
  double min_f = 0.0, max_f = 0.0;  ///< over the scene points
  /// -ln P(F | object) + ln P(F | background): the ellipsoid's share of the unary difference.
  /// Valid after BuildEllipsoidModel (which sets the constants below).
  double NegLogRatio(double f) const {
    if (!valid) return 0.0;
    return f >= 0 ? f * f * half_inv_var + outside_offset : inside_value;
  }
  // eq. 4.6 (the Gaussian normalised as a density) against eq. 4.7, precomputed:
  double half_inv_var = 0.0;    ///< 1 / (2 sigma_al^2)
  double outside_offset = 0.0;  ///< ln(sqrt(2 pi) sigma_al) + ln P_bg
  double inside_value = 0.0;    ///< -ln(0.5 / |min F|) + ln P_bg
};

/// Builds the model: ellipsoid fitted to `object_points`, F evaluated on `scene_points` (which
/// set min F and max F and the sign); sigma_al >= min_sigma_fraction |min F|. valid = false when
/// the fit fails.
EllipsoidModel BuildEllipsoidModel(const std::vector<Eigen::Vector3d>& object_points,
                                   const std::vector<Eigen::Vector3d>& scene_points,
                                   const EllipsoidFitOptions& options, double min_sigma_fraction);

}  // namespace armeye::oneclick_detail
