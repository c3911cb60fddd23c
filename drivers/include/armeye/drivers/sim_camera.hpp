// The simulated end-effector camera: a Camera that renders a scene (armeye/sim) at the pose
// the arm's encoders report, so that the whole acquisition path (kinematics, control, settle,
// timing, scan writing) runs unchanged in simulation.
//
// Frames are exposed on a fixed clock (fps) from Open(); Grab waits for the first exposure at or
// after the requested time, asks the pose source for T_base_camera at that instant (FK of the
// measured joints nearest in time times the hand-eye transform) and renders it. The scene may sit
// anywhere relative to the arm (T_base_scene, a yaw and a translation so z stays up). Each frame
// carries the simulator's truth in the arm's base frame: depth, labels, the handle box, and the
// image without the projector pattern.
//
// Faults for tests of the layers above: stop delivering after N frames (a missing frame).
// Not thread-safe (one owner, as every Camera); rendering itself uses `threads` workers.
#pragma once

#include <functional>
#include <memory>
#include <optional>

#include "armeye/drivers/camera.hpp"
#include "armeye/sim/scene.hpp"

namespace armeye {

struct SimCameraOptions {
  double fps = 15.0;
  bool sensor_noise = true;
  bool projector = true;  ///< cast the scene's projector pattern (when it has one)
  int threads = 0;        ///< render workers; 0 = all cores
  /// Where the scene's frame sits in the arm's base frame.
  Eigen::Isometry3d T_base_scene = Eigen::Isometry3d::Identity();
  /// Intrinsics of the delivered images; unset = the scene's sensor camera.
  std::optional<PinholeCamera> camera;
  /// >= 0: after this many frames the camera stops delivering (Grab times out).
  int fail_after_frames = -1;
  /// Fault injection at run time (simulation.camera.fault_file): read at every Grab. Missing or
  /// empty: no fault. "missing": no frame is delivered (Grab times out). "late <ms>": every
  /// frame is exposed <ms> later than it would be. Anything else: Grab fails naming the file.
  std::string fault_file;

  bool IsValid(std::string* error) const;
};

/// T_base_camera at a CLOCK_MONOTONIC instant; an error when no reading covers it.
using CameraPoseSource = std::function<Status(std::int64_t stamp_ns, Eigen::Isometry3d* T)>;

/// Throws std::invalid_argument for invalid options or scene, or a missing pose source.
std::unique_ptr<Camera> MakeSimCamera(sim::Scene scene, CameraPoseSource pose,
                                      SimCameraOptions options);

/// T_base_scene that puts the scene's reference camera pose onto `T_base_target`, using only a
/// rotation about z and a translation (the scene's vertical stays vertical): the reference
/// camera's position lands on the target's, its viewing direction's heading on the target's.
Eigen::Isometry3d AlignSceneReference(const sim::Scene& scene,
                                      const Eigen::Isometry3d& T_base_target);

}  // namespace armeye
