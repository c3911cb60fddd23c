#include <stdexcept>

#include "armeye/daemon/pipeline.hpp"
#include "armeye/io/scan_io.hpp"

namespace armeye::daemon {

ReplayAcquisition::ReplayAcquisition(std::filesystem::path scan_dir)
    : scan_dir_(std::move(scan_dir)) {
  ScanReadOptions header_only;
  header_only.load_images = false;
  header_only.load_gt_depth = false;
  const Scan s = ReadScan(scan_dir_, header_only);
  width_ = s.camera.width;
  height_ = s.camera.height;
}

Status ReplayAcquisition::Acquire(const ScanRequest& request, const std::filesystem::path& dir,
                                  const std::atomic<bool>& cancel) {
  try {
    Scan scan = ReadScan(scan_dir_);
    if (cancel) return Status::Error("replay " + scan_dir_.string() + ": cancelled");
    scan.source = "replay of " + scan_dir_.string() + " for request " + request.request_id +
                  (scan.source.empty() ? "" : " (" + scan.source + ")");
    WriteScan(scan, dir);
    return Status::Ok();
  } catch (const std::exception& e) {
    return Status::Error(std::string("replay: ") + e.what());
  }
}

std::pair<int, int> ReplayAcquisition::ImageSize() const {
  return {width_, height_};
}

std::unique_ptr<AcquisitionStep> MakeAcquisition(const AcquisitionConfig& config) {
  if (config.source == "replay") return std::make_unique<ReplayAcquisition>(config.replay_scan);
  if (config.source == "robot") {
    throw std::runtime_error(
        "daemon.acquisition.source: robot is built with the robot's joints (MakeRobotParts)");
  }
  throw std::runtime_error("daemon.acquisition.source: '" + config.source +
                           "' is not available in this build");
}

}  // namespace armeye::daemon
