// The end-effector camera as the acquisition sees it: open (configure and start streaming),
// grab the next frame exposed after a given time, close. Implementations: V4L2 (v4l2.hpp) and
// the simulated camera that renders a scene at the arm's measured pose (sim_camera.hpp).
//
// Images are 8-bit gray (CV_8UC1) of the calibration's size, undistorted or not as the
// calibration says (the scan stores the distortion). Stamps are CLOCK_MONOTONIC ns
// (arm_clock.hpp), the clock of the joint readings, so a frame can be matched to the encoder
// readings nearest in time.
//
// Not thread-safe: one thread (the scanner's) owns a Camera.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "armeye/core/camera.hpp"
#include "armeye/core/scan.hpp"
#include "armeye/drivers/status.hpp"

namespace armeye {

/// One captured image.
struct CameraFrame {
  cv::Mat image;               ///< CV_8UC1, calibration size
  std::int64_t stamp_ns = 0;   ///< CLOCK_MONOTONIC start of exposure (estimated where needed)
  std::uint64_t sequence = 0;  ///< driver frame counter; gaps mean frames were dropped

  // Simulated cameras only (empty for real ones): the truth of this frame.
  cv::Mat gt_depth_m;                    ///< CV_32F metres along the optical axis, NaN = nothing
  cv::Mat gt_labels;                     ///< CV_16U instance ids, 0 = background
  std::optional<HandleTruth> gt_handle;  ///< door handle box in the arm's base frame
  cv::Mat appearance;  ///< the image without the projected pattern, when there is one
  std::optional<Eigen::Isometry3d> T_base_camera_rendered;  ///< the pose it was rendered at
};

class Camera {
 public:
  virtual ~Camera() = default;
  /// Configures the device and starts streaming. Error names the device and the step.
  virtual Status Open() = 0;
  /// The next frame whose exposure started at or after not_before_ns (older frames still
  /// queued are dropped). Error on timeout (timeout_s), on a vanished device, or when the
  /// device was not opened. A corrupt frame is dropped and the wait goes on.
  virtual Status Grab(std::int64_t not_before_ns, double timeout_s, CameraFrame* frame) = 0;
  /// Stops streaming and releases the device. Idempotent; safe after the device vanished.
  virtual void Close() = 0;
  /// Intrinsics of the delivered images.
  virtual const PinholeCamera& calibration() const = 0;
  /// One line for logs: device, driver, format, size.
  virtual std::string description() const = 0;
};

}  // namespace armeye
