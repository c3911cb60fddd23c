// systemd integration: sd_notify (READY=1, STATUS=, STOPPING=1, WATCHDOG=1) and logging to the
// journal with structured fields (sd_journal_send), or one line on stderr when stderr is not the
// journal (run by hand, in tests).
//
// Thread safety: every function may be called from any thread.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace armeye::daemon {

enum class LogLevel { kError = 3, kWarning = 4, kInfo = 6, kDebug = 7 };

/// Extra journal fields: {"ARMEYE_REQUEST_ID", "r1"} (names upper case, [A-Z0-9_]).
using LogFields = std::vector<std::pair<std::string, std::string>>;

/// Logs `message` at `level` with fields. Journal when JOURNAL_STREAM names our stderr (what
/// systemd sets for services), else "armeyed: <level>: <message> [KEY=value ...]" on stderr.
void Log(LogLevel level, const std::string& message, const LogFields& fields = {});

/// sd_notify to the service manager; no-ops when not started by systemd (NOTIFY_SOCKET unset).
class ServiceNotifier {
 public:
  ServiceNotifier();
  void Ready(const std::string& status);
  void Status(const std::string& status);
  void Stopping(const std::string& status);
  /// Sends WATCHDOG=1 at most every half watchdog interval (cheap to call every cycle).
  void Watchdog();
  /// The watchdog interval systemd asked for (WatchdogSec=), 0 when none.
  std::uint64_t watchdog_usec() const { return watchdog_usec_; }

 private:
  std::uint64_t watchdog_usec_ = 0;
  std::int64_t last_watchdog_ns_ = 0;
};

}  // namespace armeye::daemon
