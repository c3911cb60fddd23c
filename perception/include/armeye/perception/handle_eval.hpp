// Scoring a handle box against the true one: centre, size, 3-D overlap, door normal, and the
// thesis' error types of table 2.2 decided from the two boxes.
//
// Input: two OrientedBox in the same frame (base), axes rows (long, second, door normal toward
// the camera), and the estimate's door normal. Output: HandleErrors. Pure geometry, thread-safe.
#pragma once

#include <string>

#include <Eigen/Core>

#include "armeye/core/cloud.hpp"

namespace armeye {

/// Volume (m^3) of the intersection of two oriented boxes, exact up to rounding: each box's faces
/// are clipped by the other box's half-spaces and the volume follows from the divergence theorem
/// (V = 1/3 sum over faces of (n . p) * area); faces shared by both boxes count once.
double OrientedBoxIntersectionVolume(const OrientedBox& a, const OrientedBox& b);

/// Intersection over union of two oriented boxes; 0 when the union has no volume.
double OrientedBoxIoU(const OrientedBox& a, const OrientedBox& b);

/// Tolerances of the error types (beyond the thesis, which judged them by eye).
struct HandleErrorOptions {
  double protrusion_tolerance_m = 0.002;    ///< L, F and S need more than this
  double misalignment_tolerance_deg = 2.0;  ///< M needs more than this

  bool IsValid(std::string* error) const;
};

struct HandleErrors {
  double center_error_m = 0.0;
  /// Estimate minus truth per truth axis (long, second, normal); each estimate axis is matched to
  /// the truth axis it is most parallel to (a round knob's long axis is arbitrary).
  Eigen::Vector3d size_error_m = Eigen::Vector3d::Zero();
  double iou = 0.0;
  double normal_error_deg = 0.0;  ///< between the estimate's door normal and the truth's third axis
  /// How far the true box pokes out through the estimate's front face (the face toward the
  /// camera), through its four side faces, and how far the estimate reaches beyond the true box;
  /// negative = inside by that much.
  double front_protrusion_m = 0.0;
  double side_protrusion_m = 0.0;
  double excess_m = 0.0;
  bool larger = false;      ///< L: the box is larger than the handle
  bool front = false;       ///< F: the handle protrudes through the front of the box
  bool side = false;        ///< S: the handle protrudes through a side of the box
  bool misaligned = false;  ///< M: the box is misaligned with the door plane

  /// The letters of table 2.2 that apply, in order L F S M ("" when none).
  std::string Types() const;
};

/// Compares an estimated handle box with the true one. `estimated_door_normal` is the finder's
/// door normal (unit; pass estimate.axes.row(2) when unknown). Throws std::invalid_argument for
/// invalid options.
HandleErrors CompareHandleBoxes(const OrientedBox& truth, const OrientedBox& estimate,
                                const Eigen::Vector3d& estimated_door_normal,
                                const HandleErrorOptions& options = {});

}  // namespace armeye
