#include "armeye/sim/scene.hpp"

#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include <yaml-cpp/yaml.h>

namespace armeye::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

bool Fail(std::string* error, const std::string& why) {
  if (error) *error = why;
  return false;
}

bool InUnit(const Eigen::Vector3d& c) {
  return c.allFinite() && c.minCoeff() >= 0.0 && c.maxCoeff() <= 1.0;
}

}  // namespace

bool Material::IsValid(std::string* error) const {
  if (!InUnit(color) || !InUnit(color2)) return Fail(error, "colours must be in [0, 1]");
  if (!(scale_m > 0.0) || !std::isfinite(scale_m))
    return Fail(error, "scale_m must be positive, got " + std::to_string(scale_m));
  if (!(contrast >= 0.0 && contrast <= 1.0)) return Fail(error, "contrast must be in [0, 1]");
  if (!(specular >= 0.0) || !std::isfinite(specular))
    return Fail(error, "specular must be >= 0 and finite");
  if (!(shininess >= 1.0) || !std::isfinite(shininess))
    return Fail(error, "shininess must be >= 1 and finite");
  if (!(reflectivity >= 0.0 && reflectivity <= 1.0))
    return Fail(error, "reflectivity must be in [0, 1]");
  return true;
}

bool Primitive::IsValid(std::string* error) const {
  if (!size_m.allFinite()) return Fail(error, "sizes must be finite");
  if (!T_object_part.matrix().allFinite()) return Fail(error, "pose must be finite");
  switch (shape) {
    case Shape::kPlane:
      if (size_m.x() < 0.0 || size_m.y() < 0.0)
        return Fail(error, "plane size_m must be >= 0 (0 = infinite)");
      return true;
    case Shape::kBox:
    case Shape::kEllipsoid:
      if (size_m.minCoeff() <= 0.0) return Fail(error, "all three sizes must be positive");
      return true;
    case Shape::kSphere:
      if (size_m.x() <= 0.0) return Fail(error, "radius_m must be positive");
      return true;
    case Shape::kCylinder:
    case Shape::kCapsule:
      if (size_m.x() <= 0.0) return Fail(error, "radius_m must be positive");
      if (size_m.z() <= 0.0 && shape == Shape::kCylinder)
        return Fail(error, "length_m must be positive");
      if (size_m.z() < 0.0) return Fail(error, "length_m must be >= 0");
      return true;
  }
  return Fail(error, "unknown shape");
}

Eigen::Isometry3d Trajectory::Pose(int i) const {
  Eigen::Isometry3d T = T_base_reference;
  T.translation() += static_cast<double>(i - reference) * step_m * direction_base;
  return T;
}

std::vector<Eigen::Isometry3d> Trajectory::Poses() const {
  std::vector<Eigen::Isometry3d> out;
  for (int i = 0; i < count; ++i) out.push_back(Pose(i));
  return out;
}

bool Scene::IsValid(std::string* error) const {
  std::string why;
  if (!sensor.camera.IsValid(&why)) return Fail(error, "camera: " + why);
  if (!(sensor.exposure > 0.0) || !(sensor.noise_sigma >= 0.0) || !(sensor.blur_sigma_px >= 0.0) ||
      !(sensor.gamma > 0.0))
    return Fail(error, "sensor: exposure and gamma must be positive, noise and blur >= 0");
  for (std::size_t i = 0; i < materials.size(); ++i)
    if (!materials[i].IsValid(&why))
      return Fail(error, "materials[" + std::to_string(i) + "]: " + why);
  std::set<int> labels;
  int handles = 0, doors = 0;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const Object& o = objects[i];
    const std::string key = "objects[" + std::to_string(i) + "] (" + o.name + ")";
    if (o.parts.empty()) return Fail(error, key + ": has no parts");
    for (std::size_t k = 0; k < o.parts.size(); ++k) {
      if (!o.parts[k].IsValid(&why))
        return Fail(error, key + ".parts[" + std::to_string(k) + "]: " + why);
      if (o.parts[k].material < 0 || o.parts[k].material >= static_cast<int>(materials.size()))
        return Fail(error, key + ".parts[" + std::to_string(k) + "]: material index out of range");
    }
    if (o.label < 0 || o.label > 65535) return Fail(error, key + ": label must be in [0, 65535]");
    if (o.label != 0 && !labels.insert(o.label).second)
      return Fail(error, key + ": label " + std::to_string(o.label) + " is used twice");
    handles += o.role == Role::kHandle;
    doors += o.role == Role::kDoor;
  }
  if (handles > 1) return Fail(error, "objects: more than one handle");
  if (doors > 1) return Fail(error, "objects: more than one door");
  if (handles == 1 && doors == 0) return Fail(error, "objects: a handle needs a door");
  if (!(ambient >= 0.0)) return Fail(error, "lights.ambient must be >= 0");
  for (const PointLight& l : lights)
    if (!l.position_m.allFinite() || !(l.intensity >= 0.0) || !(l.reference_distance_m > 0.0))
      return Fail(error, "lights.points: position must be finite, intensity >= 0, distance > 0");
  if (projector.enabled &&
      (!(projector.fov_deg > 0.0 && projector.fov_deg < 170.0) || projector.resolution_px < 8 ||
       !(projector.dot_density > 0.0 && projector.dot_density < 1.0) ||
       !(projector.intensity >= 0.0) || !(projector.reference_distance_m > 0.0)))
    return Fail(error,
                "projector: fov_deg in (0, 170), resolution_px >= 8, dot_density in (0, 1), "
                "intensity >= 0, reference_distance_m > 0");
  const Trajectory& t = trajectory;
  if (t.count < 1) return Fail(error, "trajectory.count must be >= 1");
  if (t.reference < 0 || t.reference >= t.count)
    return Fail(error, "trajectory.reference " + std::to_string(t.reference) +
                           " is out of range for " + std::to_string(t.count) + " frames");
  if (!(std::abs(t.direction_base.norm() - 1.0) < 1e-9))
    return Fail(error, "trajectory.direction must be a unit vector");
  if (!(t.step_m >= 0.0) || !std::isfinite(t.step_m))
    return Fail(error, "trajectory.step_m must be >= 0");
  return true;
}

int Scene::PrimitiveCount() const {
  int n = 0;
  for (const Object& o : objects) n += static_cast<int>(o.parts.size());
  return n;
}

const Object* Scene::Handle() const {
  for (const Object& o : objects)
    if (o.role == Role::kHandle) return &o;
  return nullptr;
}

const Object* Scene::Door() const {
  for (const Object& o : objects)
    if (o.role == Role::kDoor) return &o;
  return nullptr;
}

PinholeCamera DefaultCamera() {
  PinholeCamera c;
  c.width = 656;
  c.height = 491;
  c.fx = 1616.0;
  c.fy = 1616.0;
  c.cx = (c.width - 1) / 2.0;
  c.cy = (c.height - 1) / 2.0;
  return c;
}

Eigen::Isometry3d LookAt(const Eigen::Vector3d& position_base_m,
                         const Eigen::Vector3d& target_base_m) {
  const Eigen::Vector3d forward = target_base_m - position_base_m;
  if (!(forward.norm() > 1e-12)) throw std::invalid_argument("look_at: target equals position");
  const Eigen::Vector3d z = forward.normalized();
  const Eigen::Vector3d right = z.cross(Eigen::Vector3d::UnitZ());
  if (right.norm() < 1e-9) throw std::invalid_argument("look_at: view direction is vertical");
  const Eigen::Vector3d x = right.normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = z;
  T.translation() = position_base_m;
  return T;
}

// ---------------------------------------------------------------------------------------------
// Parsing

namespace {

class Parser {
 public:
  explicit Parser(std::string source) : source_(std::move(source)) {}

  [[noreturn]] void Fail(const std::string& key, const std::string& problem) const {
    throw std::runtime_error(source_ + ": " + key + ": " + problem);
  }

  void CheckKeys(const YAML::Node& node, const std::string& key,
                 const std::set<std::string>& allowed) const {
    if (!node.IsMap()) Fail(key, "expected a mapping");
    for (const auto& kv : node) {
      const std::string k = kv.first.as<std::string>();
      if (!allowed.count(k)) {
        std::string list;
        for (const std::string& a : allowed) list += (list.empty() ? "" : ", ") + a;
        Fail(Join(key, k), "unknown key (allowed: " + list + ")");
      }
    }
  }

  static std::string Join(const std::string& a, const std::string& b) {
    return a.empty() ? b : a + "." + b;
  }

  double Number(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar()) Fail(key, "expected a number");
    double v = 0.0;
    try {
      v = n.as<double>();
    } catch (const YAML::Exception&) {
      Fail(key, "expected a number, got '" + n.Scalar() + "'");
    }
    if (!std::isfinite(v)) Fail(key, "must be finite");
    return v;
  }

  double Number(const YAML::Node& map, const std::string& parent, const std::string& name,
                double fallback) const {
    const YAML::Node n = map[name];
    return n ? Number(n, Join(parent, name)) : fallback;
  }

  int Integer(const YAML::Node& map, const std::string& parent, const std::string& name,
              int fallback) const {
    const YAML::Node n = map[name];
    if (!n) return fallback;
    const std::string key = Join(parent, name);
    if (!n.IsScalar()) Fail(key, "expected an integer");
    try {
      return n.as<int>();
    } catch (const YAML::Exception&) {
      Fail(key, "expected an integer, got '" + n.Scalar() + "'");
    }
  }

  bool Bool(const YAML::Node& map, const std::string& parent, const std::string& name,
            bool fallback) const {
    const YAML::Node n = map[name];
    if (!n) return fallback;
    try {
      return n.as<bool>();
    } catch (const YAML::Exception&) {
      Fail(Join(parent, name), "expected true or false");
    }
  }

  std::string Text(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar()) Fail(key, "expected text");
    return n.Scalar();
  }

  std::vector<double> Numbers(const YAML::Node& n, const std::string& key,
                              std::size_t count) const {
    if (!n.IsSequence() || n.size() != count)
      Fail(key, "expected a list of " + std::to_string(count) + " numbers");
    std::vector<double> v;
    for (std::size_t i = 0; i < n.size(); ++i)
      v.push_back(Number(n[i], key + "[" + std::to_string(i) + "]"));
    return v;
  }

  Eigen::Vector3d Vec3(const YAML::Node& n, const std::string& key) const {
    const std::vector<double> v = Numbers(n, key, 3);
    return {v[0], v[1], v[2]};
  }

  // A colour is a gray level or [r, g, b], each in [0, 1].
  Eigen::Vector3d Color(const YAML::Node& n, const std::string& key) const {
    const Eigen::Vector3d c =
        n.IsSequence() ? Vec3(n, key) : Eigen::Vector3d::Constant(Number(n, key));
    if (!InUnit(c)) Fail(key, "colour values must be in [0, 1]");
    return c;
  }

  // position_m plus either rpy_deg (R = Rz(yaw) Ry(pitch) Rx(roll)), axis (local z along it) or
  // look_at_m (camera-like: z toward the target, x horizontal).
  Eigen::Isometry3d Pose(const YAML::Node& map, const std::string& key) const {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    if (map["position_m"]) T.translation() = Vec3(map["position_m"], Join(key, "position_m"));
    const int given = (map["rpy_deg"] ? 1 : 0) + (map["axis"] ? 1 : 0) + (map["look_at_m"] ? 1 : 0);
    if (given > 1) Fail(key, "give only one of rpy_deg, axis, look_at_m");
    if (map["rpy_deg"]) {
      const Eigen::Vector3d rpy = Vec3(map["rpy_deg"], Join(key, "rpy_deg")) * (kPi / 180.0);
      T.linear() = (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
                    Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
                    Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
                       .toRotationMatrix();
    } else if (map["axis"]) {
      const Eigen::Vector3d a = Vec3(map["axis"], Join(key, "axis"));
      if (a.norm() < 1e-12) Fail(Join(key, "axis"), "must not be zero");
      T.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), a.normalized())
                       .toRotationMatrix();
    } else if (map["look_at_m"]) {
      try {
        T = LookAt(T.translation(), Vec3(map["look_at_m"], Join(key, "look_at_m")));
      } catch (const std::invalid_argument& e) {
        Fail(Join(key, "look_at_m"), e.what());
      }
    }
    return T;
  }

  Material ParseMaterial(const YAML::Node& n, const std::string& key) const {
    CheckKeys(n, key,
              {"texture", "color", "color2", "scale_m", "contrast", "specular", "shininess",
               "reflectivity"});
    Material m;
    if (n["texture"]) {
      static const std::map<std::string, Texture> kTextures = {
          {"flat", Texture::kFlat},
          {"wood", Texture::kWood},
          {"painted_wood", Texture::kPaintedWood},
          {"checker", Texture::kChecker},
          {"noise", Texture::kNoise},
          {"sand", Texture::kSand}};
      const std::string t = Text(n["texture"], Join(key, "texture"));
      const auto it = kTextures.find(t);
      if (it == kTextures.end())
        Fail(Join(key, "texture"),
             "unknown texture '" + t + "' (flat, wood, painted_wood, checker, noise, sand)");
      m.texture = it->second;
      if (m.texture == Texture::kPaintedWood) m.contrast = 0.12;
    }
    if (n["color"]) m.color = Color(n["color"], Join(key, "color"));
    if (n["color2"]) m.color2 = Color(n["color2"], Join(key, "color2"));
    m.scale_m = Number(n, key, "scale_m", m.scale_m);
    m.contrast = Number(n, key, "contrast", m.contrast);
    m.specular = Number(n, key, "specular", m.specular);
    m.shininess = Number(n, key, "shininess", m.shininess);
    m.reflectivity = Number(n, key, "reflectivity", m.reflectivity);
    std::string why;
    if (!m.IsValid(&why)) Fail(key, why);
    return m;
  }

  Primitive ParsePart(const YAML::Node& n, const std::string& key,
                      const std::map<std::string, int>& materials, int default_material,
                      bool object_level) const {
    if (!n.IsMap()) Fail(key, "expected a mapping");
    static const std::set<std::string> kPartKeys = {"shape",    "size_m",  "radius_m",
                                                    "length_m", "radii_m", "position_m",
                                                    "rpy_deg",  "axis",    "material"};
    if (!object_level) CheckKeys(n, key, kPartKeys);
    Primitive p;
    if (!n["shape"]) Fail(Join(key, "shape"), "missing");
    const std::string shape = Text(n["shape"], Join(key, "shape"));
    static const std::map<std::string, Shape> kShapes = {
        {"plane", Shape::kPlane},         {"box", Shape::kBox},
        {"sphere", Shape::kSphere},       {"cylinder", Shape::kCylinder},
        {"ellipsoid", Shape::kEllipsoid}, {"capsule", Shape::kCapsule}};
    const auto it = kShapes.find(shape);
    if (it == kShapes.end())
      Fail(Join(key, "shape"),
           "unknown shape '" + shape + "' (plane, box, sphere, cylinder, ellipsoid, capsule)");
    p.shape = it->second;
    auto require = [&](const char* name) {
      if (!n[name]) Fail(Join(key, name), "missing (needed by a " + shape + ")");
      return n[name];
    };
    auto refuse = [&](std::initializer_list<const char*> names) {
      for (const char* name : names)
        if (n[name]) Fail(Join(key, name), "does not apply to a " + shape);
    };
    switch (p.shape) {
      case Shape::kPlane:
        refuse({"radius_m", "length_m", "radii_m"});
        if (n["size_m"]) {
          const std::vector<double> s = Numbers(n["size_m"], Join(key, "size_m"), 2);
          p.size_m = {s[0], s[1], 0.0};
        }
        break;
      case Shape::kBox:
        refuse({"radius_m", "length_m", "radii_m"});
        p.size_m = Vec3(require("size_m"), Join(key, "size_m"));
        break;
      case Shape::kSphere:
        refuse({"size_m", "length_m", "radii_m"});
        p.size_m.x() = Number(require("radius_m"), Join(key, "radius_m"));
        break;
      case Shape::kCylinder:
      case Shape::kCapsule:
        refuse({"size_m", "radii_m"});
        p.size_m.x() = Number(require("radius_m"), Join(key, "radius_m"));
        p.size_m.z() = Number(require("length_m"), Join(key, "length_m"));
        break;
      case Shape::kEllipsoid:
        refuse({"size_m", "radius_m", "length_m"});
        p.size_m = Vec3(require("radii_m"), Join(key, "radii_m"));
        break;
    }
    if (!object_level) p.T_object_part = Pose(n, key);
    p.material = default_material;
    if (n["material"]) {
      const std::string m = Text(n["material"], Join(key, "material"));
      const auto mit = materials.find(m);
      if (mit == materials.end()) Fail(Join(key, "material"), "unknown material '" + m + "'");
      p.material = mit->second;
    }
    if (p.material < 0) Fail(Join(key, "material"), "missing (and the object has none)");
    std::string why;
    if (!p.IsValid(&why)) Fail(key, why);
    return p;
  }

  Scene ParseRoot(const YAML::Node& root) const {
    if (!root.IsMap()) Fail("(top)", "expected a YAML mapping");
    CheckKeys(root, "",
              {"name", "seed", "camera", "sensor", "materials", "lights", "projector", "objects",
               "trajectory"});
    Scene s;
    if (root["name"]) s.name = Text(root["name"], "name");
    if (root["seed"]) {
      try {
        s.seed = root["seed"].as<std::uint64_t>();
      } catch (const YAML::Exception&) {
        Fail("seed", "expected a non-negative integer");
      }
    }
    s.sensor.camera = DefaultCamera();
    if (const YAML::Node c = root["camera"]) {
      CheckKeys(c, "camera", {"width", "height", "fx", "fy", "cx", "cy", "distortion", "color"});
      PinholeCamera& cam = s.sensor.camera;
      cam.width = Integer(c, "camera", "width", cam.width);
      cam.height = Integer(c, "camera", "height", cam.height);
      cam.fx = Number(c, "camera", "fx", cam.fx);
      cam.fy = Number(c, "camera", "fy", cam.fy);
      cam.cx = Number(c, "camera", "cx", (cam.width - 1) / 2.0);
      cam.cy = Number(c, "camera", "cy", (cam.height - 1) / 2.0);
      if (c["distortion"]) {
        const std::vector<double> d = Numbers(c["distortion"], "camera.distortion", 5);
        std::copy(d.begin(), d.end(), cam.distortion.begin());
      }
      s.sensor.color = Bool(c, "camera", "color", false);
      std::string why;
      if (!cam.IsValid(&why)) Fail("camera", why);
    }
    if (const YAML::Node n = root["sensor"]) {
      CheckKeys(n, "sensor", {"exposure", "noise_sigma", "blur_sigma_px", "gamma"});
      s.sensor.exposure = Number(n, "sensor", "exposure", s.sensor.exposure);
      s.sensor.noise_sigma = Number(n, "sensor", "noise_sigma", s.sensor.noise_sigma);
      s.sensor.blur_sigma_px = Number(n, "sensor", "blur_sigma_px", s.sensor.blur_sigma_px);
      s.sensor.gamma = Number(n, "sensor", "gamma", s.sensor.gamma);
    }

    std::map<std::string, int> material_index;
    if (const YAML::Node m = root["materials"]) {
      if (!m.IsMap()) Fail("materials", "expected a mapping of name: material");
      for (const auto& kv : m) {
        const std::string name = kv.first.as<std::string>();
        material_index[name] = static_cast<int>(s.materials.size());
        s.materials.push_back(ParseMaterial(kv.second, "materials." + name));
      }
    }

    if (const YAML::Node l = root["lights"]) {
      CheckKeys(l, "lights", {"ambient", "points"});
      s.ambient = Number(l, "lights", "ambient", s.ambient);
      if (const YAML::Node pts = l["points"]) {
        if (!pts.IsSequence()) Fail("lights.points", "expected a list");
        for (std::size_t i = 0; i < pts.size(); ++i) {
          const std::string key = "lights.points[" + std::to_string(i) + "]";
          CheckKeys(pts[i], key, {"position_m", "intensity", "reference_distance_m", "shadows"});
          PointLight p;
          if (!pts[i]["position_m"]) Fail(key + ".position_m", "missing");
          p.position_m = Vec3(pts[i]["position_m"], key + ".position_m");
          p.intensity = Number(pts[i], key, "intensity", p.intensity);
          p.reference_distance_m =
              Number(pts[i], key, "reference_distance_m", p.reference_distance_m);
          p.shadows = Bool(pts[i], key, "shadows", p.shadows);
          s.lights.push_back(p);
        }
      }
    }

    if (const YAML::Node p = root["projector"]) {
      CheckKeys(p, "projector",
                {"enabled", "position_m", "look_at_m", "fov_deg", "resolution_px", "dot_density",
                 "intensity", "reference_distance_m", "shadows"});
      Projector& pr = s.projector;
      pr.enabled = Bool(p, "projector", "enabled", true);
      if (!p["position_m"] || !p["look_at_m"]) Fail("projector", "needs position_m and look_at_m");
      pr.T_base_projector = Pose(p, "projector");
      pr.fov_deg = Number(p, "projector", "fov_deg", pr.fov_deg);
      pr.resolution_px = Integer(p, "projector", "resolution_px", pr.resolution_px);
      pr.dot_density = Number(p, "projector", "dot_density", pr.dot_density);
      pr.intensity = Number(p, "projector", "intensity", pr.intensity);
      pr.reference_distance_m =
          Number(p, "projector", "reference_distance_m", pr.reference_distance_m);
      pr.shadows = Bool(p, "projector", "shadows", pr.shadows);
    }

    if (const YAML::Node objs = root["objects"]) {
      if (!objs.IsSequence()) Fail("objects", "expected a list");
      for (std::size_t i = 0; i < objs.size(); ++i)
        s.objects.push_back(
            ParseObject(objs[i], "objects[" + std::to_string(i) + "]", material_index));
    }
    AssignLabels(&s);

    if (const YAML::Node t = root["trajectory"]) {
      CheckKeys(
          t, "trajectory",
          {"position_m", "look_at_m", "rpy_deg", "direction", "step_m", "count", "reference"});
      Trajectory& tr = s.trajectory;
      if (!t["position_m"]) Fail("trajectory.position_m", "missing");
      if (!t["look_at_m"] && !t["rpy_deg"])
        Fail("trajectory", "needs look_at_m (or rpy_deg) for the reference camera");
      tr.T_base_reference = Pose(t, "trajectory");
      tr.count = Integer(t, "trajectory", "count", 17);
      tr.reference = Integer(t, "trajectory", "reference", tr.count / 2);
      tr.step_m = Number(t, "trajectory", "step_m", 0.01);
      if (t["direction"]) {
        const Eigen::Vector3d d = Vec3(t["direction"], "trajectory.direction");
        if (d.norm() < 1e-12) Fail("trajectory.direction", "must not be zero");
        tr.direction_base = d.normalized();
      } else {
        // The camera's x axis made horizontal: the thesis' horizontal line of poses.
        Eigen::Vector3d x = tr.T_base_reference.linear().col(0);
        x.z() = 0.0;
        if (x.norm() < 1e-9) Fail("trajectory", "camera x axis is vertical; give direction");
        tr.direction_base = x.normalized();
      }
    } else {
      Fail("trajectory", "missing (the reference camera pose)");
    }

    std::string why;
    if (!s.IsValid(&why)) Fail("scene", why);
    return s;
  }

  Object ParseObject(const YAML::Node& n, const std::string& key,
                     const std::map<std::string, int>& materials) const {
    Object o;
    if (!n.IsMap()) Fail(key, "expected a mapping");
    const bool single = static_cast<bool>(n["shape"]);
    if (single) {
      CheckKeys(n, key,
                {"name", "role", "label", "shape", "size_m", "radius_m", "length_m", "radii_m",
                 "position_m", "rpy_deg", "axis", "material"});
    } else {
      CheckKeys(n, key,
                {"name", "role", "label", "position_m", "rpy_deg", "axis", "material", "parts"});
    }
    o.name = n["name"] ? Text(n["name"], Join(key, "name")) : key;
    if (n["role"]) {
      static const std::map<std::string, Role> kRoles = {{"object", Role::kObject},
                                                         {"support", Role::kSupport},
                                                         {"door", Role::kDoor},
                                                         {"handle", Role::kHandle}};
      const std::string r = Text(n["role"], Join(key, "role"));
      const auto it = kRoles.find(r);
      if (it == kRoles.end())
        Fail(Join(key, "role"), "unknown role '" + r + "' (object, support, door, handle)");
      o.role = it->second;
    }
    o.label = Integer(n, key, "label", -1);
    if (n["label"] && (o.role == Role::kSupport || o.role == Role::kDoor) && o.label != 0)
      Fail(Join(key, "label"), "support and door objects are background (label 0)");
    o.T_base_object = Pose(n, key);
    int default_material = -1;
    if (n["material"]) {
      const std::string m = Text(n["material"], Join(key, "material"));
      const auto it = materials.find(m);
      if (it == materials.end()) Fail(Join(key, "material"), "unknown material '" + m + "'");
      default_material = it->second;
    }
    if (single) {
      o.parts.push_back(ParsePart(n, key, materials, default_material, true));
    } else {
      const YAML::Node parts = n["parts"];
      if (!parts || !parts.IsSequence() || parts.size() == 0)
        Fail(Join(key, "parts"), "missing or empty (give parts or a single shape)");
      for (std::size_t k = 0; k < parts.size(); ++k)
        o.parts.push_back(ParsePart(parts[k], key + ".parts[" + std::to_string(k) + "]", materials,
                                    default_material, false));
    }
    return o;
  }

  // Labelled objects without an explicit label get the smallest free ids in file order.
  static void AssignLabels(Scene* s) {
    std::set<int> used;
    for (const Object& o : s->objects)
      if (o.label > 0) used.insert(o.label);
    int next = 1;
    for (Object& o : s->objects) {
      if (o.role == Role::kSupport || o.role == Role::kDoor) {
        o.label = 0;
      } else if (o.label < 0) {
        while (used.count(next)) ++next;
        o.label = next;
        used.insert(next);
      }
    }
  }

 private:
  std::string source_;
};

}  // namespace

Scene ParseScene(const std::string& yaml_text, const std::string& source_name) {
  const Parser parser(source_name);
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw std::runtime_error(source_name + ": invalid YAML: " + e.msg + " (line " +
                             std::to_string(e.mark.line + 1) + ")");
  }
  Scene s = parser.ParseRoot(root);
  s.source = source_name;
  return s;
}

Scene LoadSceneFile(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path.string() + ": cannot open scene file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw std::runtime_error(path.string() + ": cannot read scene file");
  Scene s = ParseScene(text.str(), path.string());
  if (s.name.empty()) s.name = path.stem().string();
  return s;
}

}  // namespace armeye::sim
