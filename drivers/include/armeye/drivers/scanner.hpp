// Scan acquisition: move the end-effector camera through planned poses and record, at each, an
// image with the encoder readings nearest in time and the camera pose computed from them.
//
// Plan (thesis 2.4 / appendix D): N camera positions on a horizontal line, `spacing_m` apart,
// centred on a target reference pose, all with the reference's orientation (default 17 poses,
// 1 cm, reference = the middle one).
//
// Acquire, for each pose: inverse kinematics (all poses are solved before the arm moves, so an
// unreachable plan never starts), a joint trajectory within the limits, wait until settled
// (position error and velocity under tolerance for N control cycles, with a timeout), grab the
// next frame exposed after settling, look up the encoder readings nearest to the frame's stamp,
// compute T_base_camera = FK(joints) * T_flange_camera, append the frame (image, pose,
// joints_rad, stamp_ns, and the simulator's ground truth when there is one) to the
// armeye-scan/1 folder. The folder is a readable scan after every frame; a fault, a timeout, a
// missing frame or a cancel stops the scan with the reason, recorded as `incomplete` in
// scan.yaml, and keeps the frames taken.
//
// Thread safety: one Acquire at a time per Scanner; `cancel` may be set from any thread.
#pragma once

#include <atomic>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "armeye/drivers/arm_control.hpp"
#include "armeye/drivers/camera.hpp"
#include "armeye/drivers/kinematics.hpp"
#include "armeye/drivers/status.hpp"

namespace armeye {

/// The line of camera positions.
struct LineScanOptions {
  int poses = 17;
  double spacing_m = 0.01;
  int reference = -1;  ///< index of the reference pose; -1 = the middle one
  /// Direction of the line in the base frame; unset = the reference camera's x axis (image
  /// right) projected on the horizontal plane. Normalised; its vertical part is removed.
  std::optional<Eigen::Vector3d> direction_base;

  bool IsValid(std::string* error) const;
};

/// Camera poses to visit, in order.
struct ScanPlan {
  std::string name = "scan";
  std::vector<Eigen::Isometry3d> T_base_camera;
  int reference = 0;
};

/// The plan of thesis 2.4: positions reference + (i - reference) * spacing * direction, all at
/// the reference orientation. Throws std::invalid_argument for invalid options or a line
/// direction that is vertical.
ScanPlan PlanLineScan(const Eigen::Isometry3d& T_base_camera_reference,
                      const LineScanOptions& options);

/// A camera pose that looks from `position_base_m` toward `look_at_base_m` with the image's up
/// direction along base +z (x right, y down, z forward). Throws when the two points coincide or
/// the view is vertical.
Eigen::Isometry3d LookAt(const Eigen::Vector3d& position_base_m,
                         const Eigen::Vector3d& look_at_base_m);

struct ScannerOptions {
  IkOptions ik;
  double settle_timeout_s = 10.0;
  double capture_timeout_s = 2.0;
  /// The encoder reading used for a frame must be at most this far from its stamp.
  double max_stamp_offset_s = 0.02;
  /// At that reading every joint must be slower than this (the arm did not move during the
  /// exposure).
  double max_capture_velocity_rad_s = 0.01;
  /// Largest joint change between consecutive poses the IK may produce (guards against the
  /// solver switching branches between neighbouring poses).
  double max_joint_step_rad = 0.5;
  /// Accept poses the arm can only reach position-first (orientation off by less than this).
  double max_orientation_error_rad = 0.05;
  /// Depth unit of the scan's 16-bit depth PNGs (ground truth in simulation).
  double depth_unit_m = 0.0001;
  /// Seed of the first pose's IK (a nominal "ready" posture, which picks the elbow and wrist
  /// branch); empty = the measured joints.
  std::vector<double> ik_seed_rad;

  bool IsValid(std::string* error) const;
};

struct ScanProgress {
  enum class Event { kPlanned, kMoving, kSettled, kCaptured, kAborted, kDone };
  Event event = Event::kPlanned;
  int pose = -1;  ///< index into the plan, -1 for the whole scan
  int poses = 0;
  std::string message;
};

const char* ScanEventName(ScanProgress::Event event);

/// What was recorded for one frame.
struct ScanFrameRecord {
  int pose = 0;
  std::vector<double> joints_rad;      ///< the encoder readings used
  std::int64_t stamp_ns = 0;           ///< the frame's stamp
  std::int64_t encoder_offset_ns = 0;  ///< reading stamp minus frame stamp
  Eigen::Isometry3d T_base_camera = Eigen::Isometry3d::Identity();  ///< from the readings
  Eigen::Isometry3d T_base_camera_planned = Eigen::Isometry3d::Identity();
  double ik_orientation_error_rad = 0.0;
  double move_s = 0.0;  ///< MoveTo until settled
};

struct ScanResult {
  Status status;  ///< ok when every planned frame was taken; else the reason it stopped
  int frames_planned = 0;
  int frames_written = 0;
  std::filesystem::path dir;
  std::vector<ScanFrameRecord> frames;
  ControlTiming timing;  ///< of the control cycle, at the end of the scan
  double elapsed_s = 0.0;
};

class Scanner {
 public:
  using ProgressCallback = std::function<void(const ScanProgress&)>;

  /// chain: the kinematics with the camera as tool, joints in the order of `control`'s bus.
  /// All three must outlive the Scanner. Throws std::invalid_argument for invalid options.
  Scanner(const KinematicChain& chain, ControlLoop& control, Camera& camera,
          ScannerOptions options);

  /// Runs the plan and writes the scan folder out_dir (created; an existing scan there is
  /// replaced frame by frame). Returns instead of throwing; result.status says why it stopped.
  ScanResult Acquire(const ScanPlan& plan, const std::filesystem::path& out_dir,
                     const std::atomic<bool>* cancel = nullptr, ProgressCallback progress = {});

  /// Joint goals for every pose of the plan, starting from `seed` (IK, as Acquire does first).
  Status SolvePlan(const ScanPlan& plan, const std::vector<double>& seed,
                   std::vector<std::vector<double>>* q,
                   std::vector<double>* orientation_error_rad) const;

  const ScannerOptions& options() const { return options_; }

 private:
  const KinematicChain& chain_;
  ControlLoop& control_;
  Camera& camera_;
  ScannerOptions options_;
};

}  // namespace armeye
