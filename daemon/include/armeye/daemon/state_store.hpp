// The daemon's state directory: every scan (and its results) in its own folder under
// <root>/scans, named "<UTC time>-<request id>" so that names sort by age, and pruned oldest
// first to a budget of scans and megabytes.
//
// Thread safety: one ScanStore per daemon, used from its worker thread.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "armeye/drivers/status.hpp"

namespace armeye::daemon {

class ScanStore {
 public:
  /// `root` is created when missing. Throws std::runtime_error naming the folder when it cannot
  /// be created or written.
  ScanStore(std::filesystem::path root, int max_scans, double max_megabytes);

  /// A new, empty folder for request `request_id` (characters other than [A-Za-z0-9._-] become
  /// '_'); never an existing one.
  Status NewScanDir(const std::string& request_id, std::filesystem::path* dir);

  /// Removes the oldest scans until at most max_scans remain and they take at most
  /// max_megabytes; `keep` (the newest scan) is never removed. Returns how many were removed.
  int Prune(const std::filesystem::path& keep);

  /// The scans now stored, oldest first.
  std::vector<std::filesystem::path> Scans() const;
  const std::filesystem::path& scans_root() const { return scans_; }

 private:
  std::filesystem::path scans_;
  int max_scans_;
  double max_megabytes_;
  int sequence_ = 0;
};

}  // namespace armeye::daemon
