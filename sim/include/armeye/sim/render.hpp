// The renderer: exact ray casting of a Scene's analytic primitives, with ground truth.
//
// Inputs: a const Scene, a pinhole camera and its pose T_base_camera (camera -> base).
// Outputs: the 8-bit image the simulated sensor would deliver (shading, shadows, the projector's
// dots, moving specular highlights, optical blur, seeded read noise, 8-bit quantisation), the true
// depth (z in the camera frame, exact for planes up to double rounding), the instance labels,
// and on request the image without the projector pattern. RenderScan builds a whole armeye Scan
// along the scene's trajectory for WriteScan (armeye/io/scan_io.hpp).
//
// Pure computation: no file or device I/O, no global state. Every function here may be called
// concurrently on the same const Scene from any number of threads, and is deterministic: the same
// scene, camera, pose and options give the same bytes, whatever the thread count.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "armeye/core/scan.hpp"
#include "armeye/sim/scene.hpp"

namespace armeye::sim {

struct RenderOptions {
  /// Cast the scene's projector pattern (when the scene has an enabled projector).
  bool projector_on = true;
  /// Also render `image_without_pattern` (the appearance image of thesis 3.7).
  bool want_image_without_pattern = false;
  /// Add seeded sensor noise; false gives the noise-free quantised image.
  bool sensor_noise = true;
  /// Mixed with Scene::seed to seed the noise of this image (RenderScan uses the frame index).
  std::uint64_t noise_seed = 0;
  /// Worker threads over image rows; 0 = std::thread::hardware_concurrency().
  int threads = 0;

  /// False with a sentence when threads < 0.
  bool IsValid(std::string* error) const;
};

struct RenderedView {
  cv::Mat image;                  ///< CV_8UC1 gray or CV_8UC3 BGR (Scene::sensor.color)
  cv::Mat image_without_pattern;  ///< same type; empty unless asked for (or no pattern: a copy)
  cv::Mat depth_m;                ///< CV_32F, z in the camera frame, NaN where no surface is hit
  cv::Mat labels;                 ///< CV_16U instance ids (Object::label), 0 = background/nothing
};

/// Renders one view. `camera` may differ from the scene's own (size, intrinsics, distortion);
/// rays go through pixel centres. Throws std::invalid_argument (one line) when the scene, camera
/// or options are invalid. Thread-safe and deterministic (see the file comment).
RenderedView Render(const Scene& scene, const PinholeCamera& camera,
                    const Eigen::Isometry3d& T_base_camera, const RenderOptions& options = {});

/// Intermediate full-frame buffers of RenderInto, kept by a caller that renders many frames so
/// that their memory is reused. Contents between calls are unspecified. Not thread-safe: one
/// scratch per concurrent call.
struct RenderScratch {
  cv::Mat levels;                  ///< CV_32F: the sensor response to the radiance, before blur
  cv::Mat levels_without_pattern;  ///< the same without the projector (appearance image)
};

/// Render() into `view`, for callers that render a stream of frames (a simulated camera, a
/// benchmark, RenderScan): each of view's matrices is reused when it already has the right size
/// and type (cv::Mat::create, so headers sharing its data see it overwritten: clone a frame you
/// keep), and `scratch` (optional) supplies the intermediate buffers. Fresh memory costs page
/// faults (on the 2-core VM of docs/sim.md, about a fifth of a frame's render time). The result
/// is the same as Render()'s, bit for bit. Throws std::invalid_argument as Render() does, or
/// when `view` is null. Thread-safe for distinct views and scratches.
void RenderInto(const Scene& scene, const PinholeCamera& camera,
                const Eigen::Isometry3d& T_base_camera, const RenderOptions& options,
                RenderedView* view, RenderScratch* scratch = nullptr);

/// Ground-truth handle box (thesis 2.3 axes) of the scene's handle as seen from a view: the tight
/// box of the handle's geometry in front of the door plane and inside the view's frustum. Axes
/// rows: long axis = largest principal direction of the geometry projected on the door plane,
/// second = normal x long, third = the door normal pointing toward the camera; size_m = full
/// extents; centre = the box centre (base frame). A near-round handle (principal values within
/// 10 %) takes the horizontal door direction as its long axis; a long axis within 1 mrad of the
/// door's horizontal or vertical is snapped to it (the principal directions come from surface
/// samples 0.5 mm apart). Extents are exact (support functions) when nothing was clipped.
/// Returns nullopt when the scene has no handle; found = false when none of it is in the view.
/// Throws std::invalid_argument when the scene has a handle but no door.
std::optional<HandleTruth> ComputeHandleTruth(const Scene& scene, const PinholeCamera& camera,
                                              const Eigen::Isometry3d& T_base_camera);

struct ScanRenderOptions {
  bool sensor_noise = true;
  int threads = 0;  ///< as RenderOptions::threads
  double depth_unit_m = 0.0001;

  bool IsValid(std::string* error) const;
};

/// Renders the scene's whole trajectory into a Scan: one frame per pose with its true
/// T_base_camera and gt depth; for the reference frame the instance labels, the handle box (when
/// the scene has a handle) and, when the projector is on, the appearance image without the
/// pattern. Image paths are left empty (WriteScan chooses them). Throws std::invalid_argument
/// for an invalid scene or options.
Scan RenderScan(const Scene& scene, const ScanRenderOptions& options = {});

}  // namespace armeye::sim
