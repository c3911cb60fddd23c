#include "armeye/daemon/systemd.hpp"

#include <sys/stat.h>
#include <systemd/sd-daemon.h>
#include <systemd/sd-journal.h>

#include <sys/uio.h>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <mutex>

namespace armeye::daemon {
namespace {

/// True when stderr is connected to the journal (systemd.exec(5), $JOURNAL_STREAM).
bool StderrIsJournal() {
  static const bool journal = [] {
    const char* js = std::getenv("JOURNAL_STREAM");
    if (js == nullptr) return false;
    unsigned long long dev = 0, ino = 0;
    if (std::sscanf(js, "%llu:%llu", &dev, &ino) != 2) return false;
    struct stat st {};
    if (fstat(2, &st) != 0) return false;
    return st.st_dev == dev && st.st_ino == ino;
  }();
  return journal;
}

const char* LevelName(LogLevel l) {
  switch (l) {
    case LogLevel::kError:
      return "error";
    case LogLevel::kWarning:
      return "warning";
    case LogLevel::kInfo:
      return "info";
    case LogLevel::kDebug:
      return "debug";
  }
  return "info";
}

std::int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

void Log(LogLevel level, const std::string& message, const LogFields& fields) {
  if (StderrIsJournal()) {
    std::vector<std::string> items;
    items.push_back("MESSAGE=" + message);
    items.push_back("PRIORITY=" + std::to_string(static_cast<int>(level)));
    items.push_back("SYSLOG_IDENTIFIER=armeyed");
    for (const auto& [k, v] : fields) {
      if (!v.empty()) items.push_back(k + "=" + v);
    }
    std::vector<iovec> iov;
    for (std::string& s : items) iov.push_back({s.data(), s.size()});
    sd_journal_sendv(iov.data(), static_cast<int>(iov.size()));
    return;
  }
  static std::mutex mutex;
  std::string line = std::string("armeyed: ") + LevelName(level) + ": " + message;
  for (const auto& [k, v] : fields) {
    if (!v.empty()) line += " " + k + "=" + v;
  }
  std::lock_guard<std::mutex> lock(mutex);
  std::cerr << line << std::endl;
}

ServiceNotifier::ServiceNotifier() {
  uint64_t usec = 0;
  if (sd_watchdog_enabled(0, &usec) > 0) watchdog_usec_ = usec;
}

void ServiceNotifier::Ready(const std::string& status) {
  sd_notify(0, ("READY=1\nSTATUS=" + status).c_str());
}

void ServiceNotifier::Status(const std::string& status) {
  sd_notify(0, ("STATUS=" + status).c_str());
}

void ServiceNotifier::Stopping(const std::string& status) {
  sd_notify(0, ("STOPPING=1\nSTATUS=" + status).c_str());
}

void ServiceNotifier::Watchdog() {
  if (watchdog_usec_ == 0) return;
  const std::int64_t now = NowNs();
  if (now - last_watchdog_ns_ < static_cast<std::int64_t>(watchdog_usec_) * 500) return;
  last_watchdog_ns_ = now;
  sd_notify(0, "WATCHDOG=1");
}

}  // namespace armeye::daemon
