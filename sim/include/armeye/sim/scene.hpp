// The simulated world: a scene of analytic primitives with materials, lights, an optional
// random-dot projector (thesis 3.7), a camera and the scan trajectory, read from a YAML file
// (configs/scenes/, format in docs/sim.md).
//
// Inputs: a scene file (or its text). Outputs: a plain `Scene` value that the renderer
// (armeye/sim/render.hpp) turns into images, depth, labels and a whole Scan. A Scene is pure data:
// copying it is cheap, and concurrent reads of one const Scene are safe.
//
// Frames: every pose is in the arm's base frame B (metres, z up). A compound object has a pose in
// B and its parts have poses in the object's frame. The camera follows SCAN_FORMAT.md (x right,
// y down, z forward).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "armeye/core/camera.hpp"

namespace armeye::sim {

/// Procedural textures, all evaluated in the primitive's own frame so that they stick to it.
enum class Texture {
  kFlat,         ///< uniform `color` (untextured paint)
  kWood,         ///< strong wood grain: rings between `color` and `color2` (figure 2.9(a))
  kPaintedWood,  ///< wood grain seen through paint: the same rings at low contrast (figure 2.9(b))
  kChecker,      ///< squares of side `scale_m` alternating `color` / `color2`
  kNoise,        ///< smooth multi-octave value noise of feature size `scale_m` (cardboard, plush)
  kSand,         ///< fine grains of size `scale_m` with a coarser undulation
};

/// Surface reflectance. Colours are linear RGB in [0, 1] (gray images use their luma).
struct Material {
  Texture texture = Texture::kFlat;
  Eigen::Vector3d color = Eigen::Vector3d::Constant(0.7);
  Eigen::Vector3d color2 = Eigen::Vector3d::Constant(0.4);  ///< second texture colour
  double scale_m = 0.01;    ///< texture feature size (ring spacing, checker side, grain size)
  double contrast = 1.0;    ///< 0 = plain `color`, 1 = full swing to `color2`
  double specular = 0.0;    ///< Blinn-Phong weight (0 = matte paint, ~1 = polished metal)
  double shininess = 20.0;  ///< Blinn-Phong exponent (larger = smaller, sharper highlights)
  double reflectivity =
      0.0;  ///< weight of a mirrored procedural room (chrome, gold); view-dependent

  /// False with a sentence for values out of range (negative, non-finite, colours outside [0,1]).
  bool IsValid(std::string* error) const;
};

enum class Shape {
  kPlane,      ///< local z = 0, normal +z; a rectangle of size_m.x * size_m.y, infinite when 0
  kBox,        ///< centred, full extents size_m
  kSphere,     ///< centred, radius size_m.x
  kCylinder,   ///< axis local z, centred, radius size_m.x, length size_m.z, capped
  kEllipsoid,  ///< centred, semi-axes size_m
  kCapsule,    ///< segment on local z of length size_m.z, centred, radius size_m.x
};

/// One analytic primitive. `T_object_part` places it in its object's frame.
struct Primitive {
  Shape shape = Shape::kBox;
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();  ///< meaning per Shape (see above)
  Eigen::Isometry3d T_object_part = Eigen::Isometry3d::Identity();
  int material = 0;  ///< index into Scene::materials

  /// False with a sentence when a size is non-positive or not finite for the shape.
  bool IsValid(std::string* error) const;
};

/// What an object is, for ground truth.
enum class Role {
  kObject,   ///< a thing to segment: gets its own instance label
  kSupport,  ///< table, floor, sand, wall: label 0 (background)
  kDoor,     ///< the door: label 0; its front face defines the door plane of the handle box
  kHandle,   ///< the door handle: own label, and the source of gt/handle.json
};

/// A rigid object: the union of its parts (levers, cups, knobs on roses).
struct Object {
  std::string name;
  Role role = Role::kObject;
  int label = 0;  ///< instance id in gt labels (0 = background); unique among labelled objects
  Eigen::Isometry3d T_base_object = Eigen::Isometry3d::Identity();
  std::vector<Primitive> parts;
};

/// A point light with hard shadows. Irradiance falls off as (reference_distance_m / d)^2.
struct PointLight {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();  ///< base frame
  double intensity = 1.0;                                ///< at reference_distance_m
  double reference_distance_m = 1.0;
  bool shadows = true;
};

/// A projector casting a static random-dot pattern on the scene (thesis 3.7, Rusu et al.): the
/// dots are fixed in the projector's image, so they stay fixed on the surfaces across the scan.
struct Projector {
  bool enabled = false;
  Eigen::Isometry3d T_base_projector = Eigen::Isometry3d::Identity();  ///< z forward, like a camera
  double fov_deg = 45.0;      ///< horizontal and vertical field of view
  int resolution_px = 1024;   ///< pattern pixels across the field of view
  double dot_density = 0.25;  ///< share of pattern pixels that are lit
  double intensity = 0.6;     ///< irradiance of a lit dot at reference_distance_m
  double reference_distance_m = 1.0;
  bool shadows = true;
};

/// Camera model plus sensor effects.
struct Sensor {
  PinholeCamera camera;        ///< default Basler A601f with 16 mm lens: 656x491, fx=fy=1616
  bool color = false;          ///< false: 8-bit gray (the A601f is monochrome); true: BGR
  double exposure = 1.0;       ///< radiance multiplier before quantisation (1 -> 255)
  double noise_sigma = 1.2;    ///< Gaussian read noise, in 8-bit grey levels
  double blur_sigma_px = 0.5;  ///< optical point spread (Gaussian sigma, px); 0 = none
  double gamma = 1.0 / 2.2;    ///< radiance -> pixel value response (1 = linear)
};

/// The scan trajectory: frames on a straight line, all with the reference's orientation.
struct Trajectory {
  Eigen::Isometry3d T_base_reference = Eigen::Isometry3d::Identity();  ///< camera -> base
  Eigen::Vector3d direction_base = Eigen::Vector3d::UnitX();           ///< unit line direction
  double step_m = 0.01;
  int count = 17;
  int reference = 8;  ///< index of the reference frame on the line

  /// T_base_camera of frame i: the reference translated by (i - reference) * step_m.
  Eigen::Isometry3d Pose(int i) const;
  std::vector<Eigen::Isometry3d> Poses() const;
};

struct Scene {
  std::string name;
  std::string source;      ///< where the scene came from (file path), for the scan's `source`
  std::uint64_t seed = 1;  ///< seeds sensor noise and the projector pattern
  std::vector<Material> materials;
  std::vector<Object> objects;
  double ambient = 0.25;  ///< ambient irradiance
  std::vector<PointLight> lights;
  Projector projector;
  Sensor sensor;
  Trajectory trajectory;

  /// False with a sentence when the scene breaks the contract: invalid camera, material or
  /// primitive, a material index out of range, duplicate labels, more than one handle or door,
  /// a trajectory with count < 1 or reference out of range, a zero direction.
  bool IsValid(std::string* error) const;
  /// Number of primitives over all objects.
  int PrimitiveCount() const;
  /// The handle / door object, or nullptr.
  const Object* Handle() const;
  const Object* Door() const;
};

/// The default camera: Basler A601f (656x491) with a 16 mm lens, fx = fy = 1616 px, centred.
PinholeCamera DefaultCamera();

/// Camera-to-base pose of a camera at `position_base_m` looking at `target_base_m` with no roll
/// (image x axis horizontal, image y pointing down as far as possible). Throws
/// std::invalid_argument when the view direction is vertical or zero.
Eigen::Isometry3d LookAt(const Eigen::Vector3d& position_base_m,
                         const Eigen::Vector3d& target_base_m);

/// Parses a scene from YAML text. `source_name` (usually the file path) starts every error.
/// Throws std::runtime_error with one line "<source_name>: <key>: <problem>" for invalid YAML,
/// unknown keys or enum values, wrong types, and anything Scene::IsValid rejects.
/// Missing optional keys take the defaults documented in docs/sim.md.
Scene ParseScene(const std::string& yaml_text, const std::string& source_name);

/// Reads and parses a scene file (the only function of armeye_sim that touches the file system).
/// Throws std::runtime_error "<file>: ..." when it cannot be read or ParseScene rejects it.
/// The scene name defaults to the file stem.
Scene LoadSceneFile(const std::filesystem::path& path);

}  // namespace armeye::sim
