#include "armeye/io/scan_io.hpp"

#include <cmath>
#include <fstream>
#include <functional>
#include <iomanip>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "armeye/core/geometry.hpp"
#include "armeye/core/text.hpp"
#include "armeye/io/image_io.hpp"
#include "armeye/io/json.hpp"

namespace fs = std::filesystem;

namespace armeye {
namespace {

constexpr const char* kFormatTag = "armeye-scan/1";

// Errors all read "<file>: <key>: <problem>".
struct Context {
  fs::path yaml_path;
  [[noreturn]] void Fail(const std::string& key, const std::string& problem) const {
    throw ScanError(yaml_path.string() + ": " + key + ": " + problem);
  }
};

template <typename T>
T Scalar(const Context& ctx, const YAML::Node& node, const std::string& key, const char* what) {
  if (!node || node.IsNull()) ctx.Fail(key, "missing");
  if (!node.IsScalar()) ctx.Fail(key, std::string("expected ") + what);
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    ctx.Fail(key, std::string("expected ") + what + ", got '" + node.Scalar() + "'");
  }
}

double FiniteNumber(const Context& ctx, const YAML::Node& node, const std::string& key) {
  const double v = Scalar<double>(ctx, node, key, "a number");
  if (!std::isfinite(v)) ctx.Fail(key, "must be finite");
  return v;
}

std::vector<double> Numbers(const Context& ctx, const YAML::Node& node, const std::string& key) {
  if (!node) ctx.Fail(key, "missing");
  if (!node.IsSequence()) ctx.Fail(key, "expected a list of numbers");
  std::vector<double> out;
  for (std::size_t i = 0; i < node.size(); ++i)
    out.push_back(FiniteNumber(ctx, node[i], key + "[" + std::to_string(i) + "]"));
  return out;
}

std::string SizeText(int w, int h) {
  return std::to_string(w) + "x" + std::to_string(h);
}

// Resolves a path written in scan.yaml relative to its folder.
fs::path Resolve(const fs::path& dir, const std::string& rel) {
  const fs::path p(rel);
  return p.is_absolute() ? p : dir / p;
}

cv::Mat LoadImageChecked(const Context& ctx, const fs::path& dir, const std::string& rel,
                         const std::string& key, const PinholeCamera& cam) {
  cv::Mat img;
  try {
    img = ReadImage8(Resolve(dir, rel));
  } catch (const std::exception& e) {
    ctx.Fail(key, "cannot read image '" + rel + "': " + e.what());
  }
  if (img.cols != cam.width || img.rows != cam.height)
    ctx.Fail(key, "image '" + rel + "' is " + SizeText(img.cols, img.rows) + " but camera is " +
                      SizeText(cam.width, cam.height));
  return img;
}

}  // namespace

Scan ReadScan(const fs::path& path, const ScanReadOptions& options) {
  std::error_code ec;
  const fs::path yaml_path = fs::is_directory(path, ec) ? path / "scan.yaml" : path;
  const fs::path dir = yaml_path.parent_path().empty() ? fs::path(".") : yaml_path.parent_path();
  const Context ctx{yaml_path};
  if (!fs::is_regular_file(yaml_path, ec))
    throw ScanError(yaml_path.string() + ": cannot open (no such file)");
  YAML::Node root;
  try {
    root = YAML::LoadFile(yaml_path.string());
  } catch (const YAML::Exception& e) {
    throw ScanError(yaml_path.string() + ": invalid YAML: " + OneLine(e.msg) + " (line " +
                    std::to_string(e.mark.line + 1) + ")");
  }
  if (!root.IsMap()) throw ScanError(yaml_path.string() + ": expected a YAML mapping");

  Scan scan;
  const std::string format = Scalar<std::string>(ctx, root["format"], "format", "a format tag");
  if (format != kFormatTag)
    ctx.Fail("format", "unknown format tag '" + format + "' (expected " + kFormatTag + ")");
  if (root["name"]) scan.name = Scalar<std::string>(ctx, root["name"], "name", "text");
  if (root["source"]) scan.source = Scalar<std::string>(ctx, root["source"], "source", "text");
  scan.depth_unit_m = FiniteNumber(ctx, root["depth_unit_m"], "depth_unit_m");
  if (!(scan.depth_unit_m > 0.0)) ctx.Fail("depth_unit_m", "must be positive");

  const YAML::Node cam = root["camera"];
  if (!cam || !cam.IsMap()) ctx.Fail("camera", "missing or not a mapping");
  PinholeCamera& c = scan.camera;
  c.width = Scalar<int>(ctx, cam["width"], "camera.width", "an integer");
  c.height = Scalar<int>(ctx, cam["height"], "camera.height", "an integer");
  if (c.width <= 0 || c.height <= 0) ctx.Fail("camera", "width and height must be positive");
  c.fx = FiniteNumber(ctx, cam["fx"], "camera.fx");
  c.fy = FiniteNumber(ctx, cam["fy"], "camera.fy");
  if (!(c.fx > 0.0))
    ctx.Fail("camera.fx", "focal length must be positive, got " + cam["fx"].Scalar());
  if (!(c.fy > 0.0))
    ctx.Fail("camera.fy", "focal length must be positive, got " + cam["fy"].Scalar());
  c.cx = FiniteNumber(ctx, cam["cx"], "camera.cx");
  c.cy = FiniteNumber(ctx, cam["cy"], "camera.cy");
  if (cam["distortion"]) {
    const std::vector<double> d = Numbers(ctx, cam["distortion"], "camera.distortion");
    if (d.size() != 5)
      ctx.Fail("camera.distortion",
               "expected 5 numbers (k1 k2 p1 p2 k3), got " + std::to_string(d.size()));
    std::copy(d.begin(), d.end(), c.distortion.begin());
  }

  const YAML::Node frames = root["frames"];
  if (!frames || !frames.IsSequence() || frames.size() == 0)
    ctx.Fail("frames", "missing or empty (a scan needs at least one frame)");
  scan.reference = Scalar<int>(ctx, root["reference"], "reference", "an integer");
  if (scan.reference < 0 || scan.reference >= static_cast<int>(frames.size()))
    ctx.Fail("reference", std::to_string(scan.reference) + " is out of range for " +
                              std::to_string(frames.size()) + " frames");

  for (std::size_t i = 0; i < frames.size(); ++i) {
    const std::string key = "frames[" + std::to_string(i) + "]";
    const YAML::Node f = frames[i];
    if (!f.IsMap()) ctx.Fail(key, "expected a mapping");
    ScanFrame frame;
    frame.image_path = Scalar<std::string>(ctx, f["image"], key + ".image", "a path");
    if (options.load_images) {
      frame.image = LoadImageChecked(ctx, dir, frame.image_path, key + ".image", c);
    } else {
      const fs::path p = Resolve(dir, frame.image_path);
      if (!fs::is_regular_file(p, ec))
        ctx.Fail(key + ".image", "cannot read image '" + frame.image_path + "': file not found");
    }
    std::string why;
    if (!RigidFromRowMajor(Numbers(ctx, f["T_base_camera"], key + ".T_base_camera"),
                           &frame.T_base_camera, &why))
      ctx.Fail(key + ".T_base_camera", why);
    if (f["joints_rad"]) frame.joints_rad = Numbers(ctx, f["joints_rad"], key + ".joints_rad");
    if (f["stamp_ns"])
      frame.stamp_ns = Scalar<std::int64_t>(ctx, f["stamp_ns"], key + ".stamp_ns", "an integer");
    if (f["gt_depth"]) {
      frame.gt_depth_path = Scalar<std::string>(ctx, f["gt_depth"], key + ".gt_depth", "a path");
      if (options.load_gt_depth) {
        try {
          frame.gt_depth_m = ReadDepthPng(Resolve(dir, frame.gt_depth_path), scan.depth_unit_m);
        } catch (const std::exception& e) {
          ctx.Fail(key + ".gt_depth", std::string("cannot read depth: ") + e.what());
        }
        if (frame.gt_depth_m.cols != c.width || frame.gt_depth_m.rows != c.height)
          ctx.Fail(key + ".gt_depth", "depth '" + frame.gt_depth_path + "' is " +
                                          SizeText(frame.gt_depth_m.cols, frame.gt_depth_m.rows) +
                                          " but camera is " + SizeText(c.width, c.height));
      }
    }
    scan.frames.push_back(std::move(frame));
  }

  if (root["incomplete"])
    scan.incomplete_reason = Scalar<std::string>(ctx, root["incomplete"], "incomplete", "text");
  if (root["appearance"]) {
    scan.appearance_path = Scalar<std::string>(ctx, root["appearance"], "appearance", "a path");
    if (options.load_images)
      scan.appearance = LoadImageChecked(ctx, dir, scan.appearance_path, "appearance", c);
  }
  if (const YAML::Node gt = root["ground_truth"]) {
    if (!gt.IsMap()) ctx.Fail("ground_truth", "expected a mapping");
    if (gt["labels"]) {
      scan.gt.labels_path = Scalar<std::string>(ctx, gt["labels"], "ground_truth.labels", "a path");
      try {
        scan.gt.labels = ReadLabelsPng(Resolve(dir, scan.gt.labels_path));
      } catch (const std::exception& e) {
        ctx.Fail("ground_truth.labels", e.what());
      }
      if (scan.gt.labels.cols != c.width || scan.gt.labels.rows != c.height)
        ctx.Fail("ground_truth.labels", "labels are " +
                                            SizeText(scan.gt.labels.cols, scan.gt.labels.rows) +
                                            " but camera is " + SizeText(c.width, c.height));
    }
    if (gt["handle"]) {
      scan.gt.handle_path = Scalar<std::string>(ctx, gt["handle"], "ground_truth.handle", "a path");
      try {
        scan.gt.handle = ReadHandleJson(Resolve(dir, scan.gt.handle_path));
      } catch (const std::exception& e) {
        ctx.Fail("ground_truth.handle", e.what());
      }
    }
  }
  return scan;
}

// ---------------------------------------------------------------------------------------------
// Writing

namespace {

bool IsInsideRelative(const std::string& p) {
  if (p.empty()) return false;
  const fs::path path(p);
  if (path.is_absolute()) return false;
  for (const auto& part : path)
    if (part == "..") return false;
  return true;
}

std::string Num(double v) {
  std::ostringstream s;
  s << std::setprecision(12) << v;
  return s.str();
}

std::string NumList(const std::vector<double>& v) {
  std::string out = "[";
  for (std::size_t i = 0; i < v.size(); ++i) out += (i ? ", " : "") + Num(v[i]);
  return out + "]";
}

std::string Quoted(const std::string& s) {
  YAML::Emitter e;
  e << YAML::DoubleQuoted << s;
  return e.c_str();
}

void WriteTextAtomically(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) throw ScanError(tmp.string() + ": cannot open for writing");
    out << text;
    out.flush();
    if (!out) throw ScanError(tmp.string() + ": short write");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw ScanError(path.string() + ": cannot replace: " + ec.message());
}

std::string ScanYaml(const Scan& s) {
  std::ostringstream y;
  const PinholeCamera& c = s.camera;
  y << "format: " << kFormatTag << "\n"
    << "name: " << Quoted(s.name) << "\n"
    << "source: " << Quoted(s.source) << "\n"
    << "depth_unit_m: " << Num(s.depth_unit_m) << "\n"
    << "camera:\n  width: " << c.width << "\n  height: " << c.height << "\n  fx: " << Num(c.fx)
    << "\n  fy: " << Num(c.fy) << "\n  cx: " << Num(c.cx) << "\n  cy: " << Num(c.cy)
    << "\n  distortion: " << NumList({c.distortion.begin(), c.distortion.end()}) << "\n"
    << "reference: " << s.reference << "\n";
  if (!s.incomplete_reason.empty()) y << "incomplete: " << Quoted(s.incomplete_reason) << "\n";
  if (!s.appearance_path.empty()) y << "appearance: " << Quoted(s.appearance_path) << "\n";
  if (!s.gt.labels_path.empty() || !s.gt.handle_path.empty()) {
    y << "ground_truth:\n";
    if (!s.gt.labels_path.empty()) y << "  labels: " << Quoted(s.gt.labels_path) << "\n";
    if (!s.gt.handle_path.empty()) y << "  handle: " << Quoted(s.gt.handle_path) << "\n";
  }
  y << "frames:\n";
  for (const ScanFrame& f : s.frames) {
    y << "  - image: " << Quoted(f.image_path) << "\n"
      << "    T_base_camera: " << NumList(RowMajor(f.T_base_camera)) << "\n";
    if (!f.gt_depth_path.empty()) y << "    gt_depth: " << Quoted(f.gt_depth_path) << "\n";
    if (f.joints_rad) y << "    joints_rad: " << NumList(*f.joints_rad) << "\n";
    if (f.stamp_ns) y << "    stamp_ns: " << *f.stamp_ns << "\n";
  }
  return y.str();
}

std::string FrameName(std::size_t i) {
  std::ostringstream s;
  s << std::setw(4) << std::setfill('0') << i;
  return s.str();
}

void WriteFile(const std::function<void()>& write) {
  try {
    write();
  } catch (const ScanError&) {
    throw;
  } catch (const std::exception& e) {
    throw ScanError(e.what());
  }
}

}  // namespace

ScanFolderWriter::ScanFolderWriter(fs::path dir, Scan header)
    : dir_(std::move(dir)), scan_(std::move(header)) {
  scan_.frames.clear();
  std::string why;
  if (!scan_.camera.IsValid(&why)) throw ScanError(dir_.string() + ": camera: " + why);
  if (!(scan_.depth_unit_m > 0.0))
    throw ScanError(dir_.string() + ": depth_unit_m must be positive");
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) throw ScanError(dir_.string() + ": cannot create folder: " + ec.message());
}

void ScanFolderWriter::AppendFrame(const ScanFrame& in) {
  const std::size_t i = scan_.frames.size();
  const std::string key = dir_.string() + ": frames[" + std::to_string(i) + "]";
  if (in.image.cols != scan_.camera.width || in.image.rows != scan_.camera.height)
    throw ScanError(key + ".image: image is " + SizeText(in.image.cols, in.image.rows) +
                    " but camera is " + SizeText(scan_.camera.width, scan_.camera.height));
  ScanFrame f = in;
  if (!IsInsideRelative(f.image_path)) f.image_path = "images/" + FrameName(i) + ".png";
  WriteFile([&] { WriteImage(dir_ / f.image_path, f.image); });
  if (!f.gt_depth_m.empty()) {
    if (f.gt_depth_m.size() != f.image.size() || f.gt_depth_m.type() != CV_32F)
      throw ScanError(key + ".gt_depth: not a CV_32F map of the camera's size");
    if (!IsInsideRelative(f.gt_depth_path)) f.gt_depth_path = "gt/depth_" + FrameName(i) + ".png";
    WriteFile([&] { WriteDepthPng(dir_ / f.gt_depth_path, f.gt_depth_m, scan_.depth_unit_m); });
  } else {
    f.gt_depth_path.clear();
  }
  scan_.frames.push_back(std::move(f));
  Flush();
}

void ScanFolderWriter::SetAppearance(const cv::Mat& image) {
  scan_.appearance = image;
  if (!IsInsideRelative(scan_.appearance_path)) scan_.appearance_path = "images/appearance.png";
  WriteFile([&] { WriteImage(dir_ / scan_.appearance_path, image); });
}

void ScanFolderWriter::SetGroundTruth(const ScanGroundTruth& gt) {
  scan_.gt = gt;
  if (!gt.labels.empty()) {
    if (gt.labels.type() != CV_16U)
      throw ScanError(dir_.string() + ": ground_truth.labels: not uint16");
    if (!IsInsideRelative(scan_.gt.labels_path)) scan_.gt.labels_path = "gt/labels.png";
    WriteFile([&] { WriteImage(dir_ / scan_.gt.labels_path, gt.labels); });
  } else {
    scan_.gt.labels_path.clear();
  }
  if (gt.handle) {
    if (!IsInsideRelative(scan_.gt.handle_path)) scan_.gt.handle_path = "gt/handle.json";
    WriteFile([&] { WriteJsonFile(dir_ / scan_.gt.handle_path, HandleToJson(*gt.handle)); });
  } else {
    scan_.gt.handle_path.clear();
  }
}

void ScanFolderWriter::MarkIncomplete(const std::string& reason) {
  scan_.incomplete_reason = reason.empty() ? "stopped early" : reason;
  Flush();
}

void ScanFolderWriter::Flush() {
  if (scan_.frames.empty()) return;  // a scan needs one frame to be readable
  Scan s = scan_;
  // An acquisition stopped before the planned reference keeps a readable scan: the reference
  // falls back to the last frame taken.
  if (s.reference >= static_cast<int>(s.frames.size()) || s.reference < 0)
    s.reference = static_cast<int>(s.frames.size()) - 1;
  WriteTextAtomically(dir_ / "scan.yaml", ScanYaml(s));
}

void WriteScan(const Scan& scan, const fs::path& dir) {
  std::string why;
  if (!scan.IsValid(&why)) throw ScanError(dir.string() + ": " + why);
  ScanFolderWriter w(dir, scan);
  if (!scan.appearance.empty()) w.SetAppearance(scan.appearance);
  w.SetGroundTruth(scan.gt);
  for (const ScanFrame& f : scan.frames) w.AppendFrame(f);
}

}  // namespace armeye
