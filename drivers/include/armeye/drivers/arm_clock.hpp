// The one clock of acquisition: CLOCK_MONOTONIC in nanoseconds. JointState::stamp_ns, camera
// frame stamps (V4L2 buffers report this clock) and control-cycle times all use it, so encoder
// readings and images can be matched in time.
#pragma once

#include <cstdint>
#include <ctime>

namespace armeye {

/// Now on CLOCK_MONOTONIC, ns. Thread-safe.
inline std::int64_t MonotonicNowNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

}  // namespace armeye
