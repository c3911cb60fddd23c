// Test set-up for anything that opens a DDS participant: loopback-only Cyclone configuration
// (configs/cyclonedds-loopback.xml) and a random ROS_DOMAIN_ID per process, so parallel runs
// on one machine never see each other. Include it in a test file and call UseLoopbackDds()
// before creating a DdsNode.
#pragma once

#include <cstdlib>
#include <random>
#include <string>

namespace armeye::daemon::testing {

/// Sets CYCLONEDDS_URI to the loopback configuration and ROS_DOMAIN_ID to a random domain in
/// [1, 100] (once per process). Returns the domain.
inline int UseLoopbackDds() {
  static const int domain = [] {
    const std::string uri =
        std::string("file://") + ARMEYE_SOURCE_DIR + "/configs/cyclonedds-loopback.xml";
    setenv("CYCLONEDDS_URI", uri.c_str(), 1);
    std::random_device rd;
    const int d = 1 + static_cast<int>(rd() % 100);
    setenv("ROS_DOMAIN_ID", std::to_string(d).c_str(), 1);
    return d;
  }();
  return domain;
}

}  // namespace armeye::daemon::testing
