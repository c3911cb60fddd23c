#include "armeye/daemon/state_store.hpp"

#include <algorithm>
#include <chrono>
#include <ctime>
#include <stdexcept>
#include <system_error>
#include <vector>

namespace armeye::daemon {
namespace {

std::string Sanitize(const std::string& id) {
  std::string s = id.substr(0, 64);
  for (char& c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '.' || c == '_' || c == '-';
    if (!ok) c = '_';
  }
  return s.empty() ? "request" : s;
}

std::uintmax_t FolderBytes(const std::filesystem::path& dir) {
  std::uintmax_t total = 0;
  std::error_code ec;
  for (auto it = std::filesystem::recursive_directory_iterator(dir, ec);
       !ec && it != std::filesystem::recursive_directory_iterator(); it.increment(ec)) {
    std::error_code fec;
    if (it->is_regular_file(fec)) total += it->file_size(fec);
  }
  return total;
}

}  // namespace

ScanStore::ScanStore(std::filesystem::path root, int max_scans, double max_megabytes)
    : scans_(std::move(root) / "scans"), max_scans_(max_scans), max_megabytes_(max_megabytes) {
  std::error_code ec;
  std::filesystem::create_directories(scans_, ec);
  if (ec) throw std::runtime_error(scans_.string() + ": cannot create: " + ec.message());
}

Status ScanStore::NewScanDir(const std::string& request_id, std::filesystem::path* dir) {
  const auto now = std::chrono::system_clock::now();
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  const int ms = static_cast<int>(
      std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000);
  std::tm utc{};
  gmtime_r(&t, &utc);
  char stamp[32];
  std::strftime(stamp, sizeof(stamp), "%Y%m%dT%H%M%S", &utc);
  char suffix[16];
  std::snprintf(suffix, sizeof(suffix), ".%03dZ-%03d", ms, sequence_++ % 1000);
  const std::filesystem::path d =
      scans_ / (std::string(stamp) + suffix + "-" + Sanitize(request_id));
  std::error_code ec;
  if (!std::filesystem::create_directory(d, ec)) {
    return Status::Error(d.string() + ": cannot create the scan folder" +
                         (ec ? ": " + ec.message() : " (exists)"));
  }
  *dir = d;
  return Status::Ok();
}

std::vector<std::filesystem::path> ScanStore::Scans() const {
  std::vector<std::filesystem::path> v;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(scans_, ec)) {
    std::error_code dec;
    if (e.is_directory(dec)) v.push_back(e.path());
  }
  std::sort(v.begin(), v.end());
  return v;
}

int ScanStore::Prune(const std::filesystem::path& keep) {
  std::vector<std::filesystem::path> scans = Scans();
  std::vector<std::uintmax_t> bytes;
  std::uintmax_t total = 0;
  for (const auto& s : scans) {
    bytes.push_back(FolderBytes(s));
    total += bytes.back();
  }
  const double budget = max_megabytes_ * 1e6;
  int removed = 0;
  std::size_t remaining = scans.size();
  for (std::size_t i = 0; i < scans.size(); ++i) {
    const bool over =
        remaining > static_cast<std::size_t>(max_scans_) || static_cast<double>(total) > budget;
    if (!over) break;
    if (scans[i] == keep) continue;
    std::error_code ec;
    std::filesystem::remove_all(scans[i], ec);
    if (ec) continue;
    total -= bytes[i];
    --remaining;
    ++removed;
  }
  return removed;
}

}  // namespace armeye::daemon
