// Reading and writing scan folders in the armeye-scan/1 layout (../shared/SCAN_FORMAT.md).
//
// scan.yaml keys beyond the shared contract, all optional:
//   appearance: images/appearance.png   reference image without the projected pattern
//   ground_truth:
//     labels: gt/labels.png             uint16 instance ids of the reference view, 0 = background
//     handle: gt/handle.json            door handle box (armeye/io/json.hpp schema)
//   incomplete: "reason"                the acquisition stopped early; frames are what was taken
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>

#include "armeye/core/scan.hpp"
#include "armeye/core/text.hpp"

namespace armeye {

/// Thrown for any unreadable or inconsistent scan. what() is one line:
/// "<file>: <key or frame>: <problem>" (control characters quoted from the input are escaped).
class ScanError : public std::runtime_error {
 public:
  explicit ScanError(const std::string& what) : std::runtime_error(OneLine(what)) {}
};

struct ScanReadOptions {
  bool load_images = true;  ///< false: paths and poses only (image sizes are still checked)
  bool load_gt_depth = true;
};

/// Reads `<dir>/scan.yaml` (or the file itself when `path` names a .yaml) and everything it names.
/// Throws ScanError for: missing or unreadable scan.yaml, unknown format tag, non-positive focal
/// length, a missing or unreadable image, an image size different from `camera`, a
/// T_base_camera without 16 numbers or not rigid, a reference out of range, ground-truth depth
/// or labels of the wrong size, a malformed handle file.
Scan ReadScan(const std::filesystem::path& path, const ScanReadOptions& options = {});

/// Writes a scan folder: images as PNG, gt depth as 16-bit PNG in scan.depth_unit_m, labels,
/// handle, appearance, then scan.yaml (written last, atomically). Paths already set in the scan
/// (image_path, ...) are kept when relative and inside the folder; others are chosen.
/// Throws ScanError when the scan is invalid or a file cannot be written.
void WriteScan(const Scan& scan, const std::filesystem::path& dir);

/// Writes a scan frame by frame, so that an acquisition that stops early keeps what it took:
/// after every AppendFrame the folder is a readable scan of the frames so far.
class ScanFolderWriter {
 public:
  /// `header` gives name, source, unit, camera and the planned reference; its frames are ignored.
  ScanFolderWriter(std::filesystem::path dir, Scan header);
  /// Writes the frame's image (and gt depth) and rewrites scan.yaml. Throws ScanError.
  void AppendFrame(const ScanFrame& frame);
  /// Reference-view extras (appearance image, ground truth); written at the next flush.
  void SetAppearance(const cv::Mat& image);
  void SetGroundTruth(const ScanGroundTruth& gt);
  /// Marks the scan as stopped early with a reason (kept in scan.yaml) and flushes.
  void MarkIncomplete(const std::string& reason);
  /// Rewrites scan.yaml now.
  void Flush();
  const Scan& scan() const { return scan_; }
  const std::filesystem::path& dir() const { return dir_; }

 private:
  std::filesystem::path dir_;
  Scan scan_;
};

}  // namespace armeye
