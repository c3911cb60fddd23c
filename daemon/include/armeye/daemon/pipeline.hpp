// The steps of one scan request, as narrow interfaces so that each implementation plugs in as it
// lands: an acquisition step (the arm and camera take a scan into a folder; or a recorded scan is
// replayed), a processing step (depth reconstruction, then the handle finder or the object
// segmentation), and the daemon publishes what the processing returns.
//
// Inputs/outputs: acquisition writes an armeye-scan/1 folder and returns a Status (a fault,
// timeout or cancellation keeps the frames taken so far in the folder, marked incomplete).
// Processing reads the Scan and returns base-frame boxes and a labelled cloud, writing its
// artefacts (depth.png, handle.json, labels.png, objects.ply) into an output folder.
//
// Thread safety: the daemon calls each step from its worker thread only, one request at a time.
// `cancel` becomes true when the daemon shuts down or faults; steps should return soon after.
#pragma once

#include <atomic>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "armeye/core/scan.hpp"
#include "armeye/daemon/config.hpp"
#include "armeye/daemon/interface.hpp"
#include "armeye/drivers/joints.hpp"

namespace armeye::daemon {

/// Takes a scan into a folder.
class AcquisitionStep {
 public:
  virtual ~AcquisitionStep() = default;
  /// Writes an armeye-scan/1 folder at `dir` (created by the caller, empty). Returns a non-ok
  /// Status naming the device or input on failure; a partial scan stays readable in `dir`.
  virtual Status Acquire(const ScanRequest& request, const std::filesystem::path& dir,
                         const std::atomic<bool>& cancel) = 0;
  /// The reference image size when known before a scan (for seed-pixel checks), else 0 x 0.
  virtual std::pair<int, int> ImageSize() const = 0;
};

/// What processing returns; every box and point is in the base frame.
struct ProcessingOutput {
  std::vector<Detection> handles;  ///< DOOR_HANDLE: 0 or 1 box
  std::vector<Detection> objects;  ///< OBJECTS / OBJECT_AT_PIXEL: one box per object
  PointCloud objects_cloud;        ///< object points with rgb and label (label = Detection::label)
  double reconstruction_s = 0.0;
  double processing_s = 0.0;
  std::string summary;  ///< one line for the result message
};

/// Reconstruction plus handle finding or segmentation.
class ProcessingStep {
 public:
  virtual ~ProcessingStep() = default;
  /// Processes `scan` for `request` (mode DOOR_HANDLE, OBJECTS or OBJECT_AT_PIXEL), writes its
  /// artefacts into `out_dir`, fills *out. Non-ok with a sentence naming the stage when a stage
  /// fails (e.g. "depth: no valid pixels", "handle: the door and the handle form one cluster").
  virtual Status Process(const Scan& scan, const ScanRequest& request,
                         const std::filesystem::path& out_dir, const std::atomic<bool>& cancel,
                         ProcessingOutput* out) = 0;
};

/// Re-processes a recorded armeye-scan/1 folder: the scan is read (and so validated) and written
/// into the request's folder, as if the arm had just taken it.
class ReplayAcquisition : public AcquisitionStep {
 public:
  /// Throws std::runtime_error (a ScanError) when `scan_dir` is not a readable scan.
  explicit ReplayAcquisition(std::filesystem::path scan_dir);
  Status Acquire(const ScanRequest& request, const std::filesystem::path& dir,
                 const std::atomic<bool>& cancel) override;
  std::pair<int, int> ImageSize() const override;

 private:
  std::filesystem::path scan_dir_;
  int width_ = 0;
  int height_ = 0;
};

/// Acquisition source robot: the drivers' Robot built from the configuration file's robot
/// sections (joints, kinematics, control, camera, scanner, simulation), shared by two parts.
/// - `arm`: the daemon's JointBus over the robot. Open checks nothing on the wire; Enable starts
///   the robot (spawns the simulated drives, enables the joints, starts the control thread,
///   opens the camera); Disable is the robot's safe stop (control stopped, drives disabled and
///   closed), deferred while a scan runs until the cancelled scan returns; Read gives the
///   control thread's latest readings (nothing while stopped) or its latched fault; ResetFaults
///   does nothing (Enable after Disable restarts the robot, the simulated drives too); Write is
///   refused (the control thread commands the joints).
/// - `acquisition`: per request, puts the mode's view in place (simulation: the scene, its
///   placement) and runs Robot::Scan on the line plan at the view's target; the scan folder is
///   written frame by frame, so a fault or cancel leaves a readable incomplete scan.
struct RobotParts {
  std::unique_ptr<JointBus> arm;
  std::unique_ptr<AcquisitionStep> acquisition;
};
/// Throws std::runtime_error naming the file and key for an invalid robot configuration or a
/// scene that cannot be loaded. `armeye_executable` runs `armeye sim drives` when spawned.
RobotParts MakeRobotParts(const DaemonConfig& config, const std::string& armeye_executable);
/// The robot source's configuration problems, one line each naming the key (empty when valid).
std::vector<std::string> RobotProblems(const DaemonConfig& config);

/// The methods this build offers for each processing stage (config keys daemon.processing.*).
std::vector<std::string> AvailableDepthMethods();
std::vector<std::string> AvailableHandleMethods();
std::vector<std::string> AvailableObjectMethods();
std::vector<std::string> AvailablePixelMethods();  ///< daemon.processing.object_at_pixel

/// The processing step for the configured methods. Throws std::invalid_argument naming the key
/// for a method not in the lists above.
std::unique_ptr<ProcessingStep> MakeProcessing(const ProcessingConfig& config,
                                               const std::string& frame_id);

/// The acquisition step the configuration names. Throws std::runtime_error naming the key.
std::unique_ptr<AcquisitionStep> MakeAcquisition(const AcquisitionConfig& config);

/// A tight oriented box of points by principal components (rows of axes = principal directions,
/// largest first, right-handed); the box of an empty set is empty at the origin.
OrientedBox PrincipalBox(const std::vector<Eigen::Vector3f>& points_m);

}  // namespace armeye::daemon
