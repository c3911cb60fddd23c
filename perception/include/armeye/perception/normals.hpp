// Surface normals of an organized depth map that keep sharp edges, and the junction type of two
// neighbouring surfaces (thesis 4.4.1, 4.5, figure 4.4).
//
// Boulch and Marlet (2012): for each pixel, triangles are formed from random pairs of points in a
// small window around it (the pixel's point and two random neighbours, as the thesis describes);
// each triangle votes with its normal, binned on an equal-area grid of the sphere; the most voted
// bin wins and the normal is the mean of the votes in it. A plane fit (least squares) averages
// across a crease; the vote picks the dominant plane on one side, so creases stay sharp.
//
// Inputs: CV_32FC3 organized points in the camera frame (NaN unknown), an optional mask of the
// pixels to compute. Output: CV_32FC3 unit normals turned toward the camera (NaN unknown). Pure
// computation, thread-safe; throws std::invalid_argument for wrong types or invalid options.
#pragma once

#include <cstdint>
#include <string>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace armeye {

struct HoughNormalOptions {
  int half_window_px = 3;  ///< neighbourhood (2r+1)^2 the triangles are drawn from
  /// Random triangles per pixel at most: drawing stops as soon as the remaining triangles could
  /// not change the winning bin (Boulch and Marlet's confidence stop, in its exact form).
  int triangles = 16;
  /// Side of the square vote grid over the Lambert azimuthal equal-area projection of the
  /// sphere (pole = toward the camera), so every bin covers about the same solid angle.
  int bins = 16;
  int min_points = 8;  ///< fewer valid neighbours -> normal unknown
  /// Triangles whose shortest edge is under this share of the window's extent are dropped
  /// (degenerate).
  double min_edge_fraction = 0.15;
  /// Random generator seed. Each pixel draws from its own stream of (seed, x, y), so results are
  /// deterministic and a pixel's normal does not depend on the mask.
  std::uint32_t seed = 12345;

  bool IsValid(std::string* error) const;
};

/// Randomized Hough-transform normals (Boulch and Marlet 2012) of the organized camera-frame
/// points where `mask` (CV_8U of the points' size; empty = everywhere) is non-zero; NaN elsewhere.
cv::Mat HoughNormals(const cv::Mat& points_camera, const HoughNormalOptions& options,
                     const cv::Mat& mask = {});

/// theta of eq. 4.11: 1 - |n_i . n_j| (0 for parallel normals, 1 for perpendicular).
inline double NormalAngleCost(const Eigen::Vector3d& n_i, const Eigen::Vector3d& n_j) {
  const double d = n_i.dot(n_j);
  return 1.0 - (d < 0 ? -d : d);
}

/// How two surfaces meet (figure 4.4); the index of the matching DML matrix.
enum class JunctionType : int { kConvex = 0, kConcave = 1, kUndetermined = 2 };

/// Junction type from the closest approach of the two normal rays p_i + s n_i and p_j + t n_j
/// (normals facing the camera, i.e. out of the surface): both s > 0 and t > 0 (in front of both
/// points) = concave, both < 0 = convex, otherwise or (nearly) parallel normals = undetermined.
/// `parallel_tolerance` is the smallest |n_i x n_j|^2 treated as non-parallel.
JunctionType ClassifyJunction(const Eigen::Vector3d& p_i, const Eigen::Vector3d& n_i,
                              const Eigen::Vector3d& p_j, const Eigen::Vector3d& n_j,
                              double parallel_tolerance = 1e-6);

}  // namespace armeye
