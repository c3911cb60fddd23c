// The robot as acquisition uses it: one object built from the configuration file that owns the
// joints (JointBus, and the simulated drives process when the configuration spawns it), the
// control thread, the camera (V4L2 or simulated) and the kinematics, and plans and runs scans.
// `armeye scan` and armeyed both use it:
//
//   armeye::RobotConfig config = armeye::LoadRobotConfig("configs/sim.yaml", {});
//   armeye::Robot robot(config);
//   if (Status s = robot.Start(); !s) ...;              // joints enabled, control at 250 Hz
//   armeye::ScanResult r = robot.Scan(out_dir, &cancel, progress);
//   robot.Stop();                                       // hold, disable, close
//
// Configuration sections read here (YAML; other sections are left to their owners; unknown keys
// inside these sections are errors, as they are usually typos):
//   joints:     the joint list (names and limits: min_rad, max_rad, max_velocity_rad_s,
//               max_acceleration_rad_s2; the bus keys belong to the joint drivers)
//   kinematics: {convention, T_base_link0, chain: [{joint, a_m, alpha_deg, d_m,
//               theta_offset_deg}], ik: {...}}
//   control:    {rate_hz, history_s, max_following_error_deg, realtime_priority,
//               settle: {position_tolerance_deg, velocity_tolerance_deg_s, cycles}}
//   camera:     {type: sim|v4l2, T_flange_camera, intrinsics, device, pixel_format, fps, buffers}
//   scanner:    {poses, spacing_m, reference, direction_base, target, settle_timeout_s, ...}
//   simulation: {ideal_joints, scene, scene_placement, camera: {fps, sensor_noise, projector,
//               threads, fail_after_frames}}  (spawn_drives and drives belong to the joint drivers)
// Angles may be given as *_deg or *_rad. docs/acq.md lists every key with its default.
#pragma once

#include <atomic>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "armeye/drivers/arm_control.hpp"
#include "armeye/drivers/camera.hpp"
#include "armeye/drivers/joints.hpp"
#include "armeye/drivers/kinematics.hpp"
#include "armeye/drivers/scanner.hpp"
#include "armeye/drivers/sim_camera.hpp"
#include "armeye/drivers/v4l2.hpp"

namespace armeye {

/// Where the scan's reference camera pose comes from.
struct ScanTarget {
  Eigen::Isometry3d T_base_camera = Eigen::Isometry3d::Identity();
};

/// The acquisition part of a configuration file, validated.
struct RobotConfig {
  std::filesystem::path file;  ///< the configuration file (relative paths are relative to it)
  std::string robot_name;
  KinematicChain chain;             ///< tool = the camera (T_flange_camera)
  std::vector<JointLimits> limits;  ///< joint order of the chain
  ControlOptions control;
  ScannerOptions scanner;
  LineScanOptions line;
  ScanTarget target;

  enum class CameraType { kSim, kV4l2 };
  CameraType camera_type = CameraType::kSim;
  V4l2Options v4l2;  ///< camera_type == kV4l2

  bool ideal_joints = false;          ///< simulation.ideal_joints: in-process IdealJointBus
  std::vector<double> initial_rad;    ///< IdealJointBus start positions (empty = the reference IK)
  std::filesystem::path scene_file;   ///< simulation.scene (resolved), empty when none
  bool align_scene_to_target = true;  ///< simulation.scene_placement: align_reference
  Eigen::Isometry3d T_base_scene = Eigen::Isometry3d::Identity();  ///< when not aligned
  SimCameraOptions sim_camera;
  /// The armeye executable that `simulation.spawn_drives` runs as `armeye sim drives`;
  /// empty = this process's own executable (right for the armeye CLI, not for armeyed).
  std::string armeye_executable;
};

/// Command-line overrides of a configuration.
struct RobotOverrides {
  std::filesystem::path scene_file;  ///< replaces simulation.scene
  std::optional<bool> ideal_joints;  ///< replaces simulation.ideal_joints
};

/// Reads and validates the acquisition sections of a configuration file. Throws
/// std::runtime_error with one line "<file>: <key>: <problem>" (the first problem found; every
/// problem when there are several, joined by "; ").
RobotConfig LoadRobotConfig(const std::filesystem::path& file, const RobotOverrides& overrides);

/// The robot. Start/Stop and Scan from one thread; the accessors are safe while running.
class Robot {
 public:
  /// Builds nothing that talks to hardware yet. Throws std::runtime_error for a scene that
  /// cannot be loaded.
  explicit Robot(RobotConfig config);
  ~Robot();
  Robot(const Robot&) = delete;
  Robot& operator=(const Robot&) = delete;

  struct StartOptions {
    /// Clear the drives' latched faults (CiA 402 fault reset / Modbus fault-reset bit) after
    /// opening the joints and before enabling them. Only on an operator's request to recover
    /// (a daemon's RECOVER): a plain start refuses a drive in fault, naming it.
    bool reset_drive_faults = false;
  };
  /// Spawns the simulated drives if configured, opens and enables the joints, starts the control
  /// thread, opens the camera. On error everything started is stopped again.
  Status Start() { return Start(StartOptions{}); }
  Status Start(const StartOptions& options);
  /// Safe stop: control thread stopped, joints disabled and closed, camera closed, simulated
  /// drives stopped. Idempotent.
  void Stop();
  bool started() const { return started_; }

  /// Simulation only: renders `scene` from now on, placed at T_base_scene (nullopt: aligned to
  /// the configured target, as simulation.scene_placement align_reference). When started, the
  /// camera is reopened on the new scene. Error for a V4L2 camera or an invalid scene (the
  /// previous scene stays). Not while Scan runs (same thread as Scan).
  Status SetScene(sim::Scene scene, const std::optional<Eigen::Isometry3d>& T_base_scene);
  /// The scene the simulated camera renders (null for a V4L2 camera).
  const sim::Scene* scene() const { return scene_ ? &*scene_ : nullptr; }

  /// The plan of the configuration (target, line options).
  ScanPlan Plan() const;
  /// Runs Plan() (or `plan`) with the configured scanner options. Requires Start().
  ScanResult Scan(const std::filesystem::path& out_dir, const std::atomic<bool>* cancel = nullptr,
                  Scanner::ProgressCallback progress = {},
                  const std::optional<ScanPlan>& plan = std::nullopt);

  const RobotConfig& config() const { return config_; }
  const KinematicChain& kinematics() const { return config_.chain; }
  /// Valid after Start().
  ControlLoop& control() { return *control_; }
  Camera& camera() { return *camera_; }
  JointBus& joints() { return *joints_; }
  /// T_base_scene used by the simulated camera (identity without a scene).
  const Eigen::Isometry3d& T_base_scene() const { return T_base_scene_; }

 private:
  Status OpenCamera();  // creates and opens camera_ (control_ running)
  struct BusHandle;     // joints and, in simulation, the drives process
  RobotConfig config_;
  std::unique_ptr<BusHandle> bus_;
  JointBus* joints_ = nullptr;
  std::unique_ptr<ControlLoop> control_;
  std::unique_ptr<Camera> camera_;
  std::optional<sim::Scene> scene_;
  Eigen::Isometry3d T_base_scene_ = Eigen::Isometry3d::Identity();
  bool started_ = false;
};

}  // namespace armeye
