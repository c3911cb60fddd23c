// Fuzz target: configuration files (configs/*.yaml): the bus and joint sections, the robot's
// acquisition sections and armeyed's own sections, parsed from the same bytes. Beyond not
// crashing: every refusal is one line, every reported problem is one line naming the file.
#include <algorithm>
#include <string>
#include <string_view>
#include <vector>

#include "armeye/daemon/config.hpp"
#include "armeye/drivers/arm.hpp"
#include "armeye/drivers/joints_config.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace armeye;
  const std::string text(reinterpret_cast<const char*>(data), size);
  fuzz::ExpectOneLineErrors("LoadBusConfigFromString", [&] {
    try {
      (void)LoadBusConfigFromString(text, "fuzz.yaml");
    } catch (const ConfigError& e) {
      // Several problems: one line each, each naming the file (and the key).
      if (e.problems().empty()) fuzz::RequireOneLine("ConfigError", "");
      for (const std::string& p : e.problems()) fuzz::RequireOneLine("ConfigError problem", p);
      std::string_view lines = e.what();
      for (std::size_t start = 0; start <= lines.size();) {
        const std::size_t end = std::min(lines.find('\n', start), lines.size());
        if (lines.substr(start, end - start).rfind("fuzz.yaml: ", 0) != 0) {
          fuzz::RequireOneLine("ConfigError line without the file", "");
        }
        start = end + 1;
      }
    }
  });
  const std::filesystem::path file = fuzz::ScratchDir() / "config.yaml";
  fuzz::WriteBytes(file, data, size);
  fuzz::ExpectOneLineErrors("LoadRobotConfig", [&] {
    RobotOverrides overrides;
    (void)LoadRobotConfig(file, overrides);
  });
  fuzz::ExpectOneLineErrors("LoadDaemonConfig", [&] {
    std::vector<std::string> problems;
    (void)daemon::LoadDaemonConfig(file, &problems);
    for (const std::string& p : problems) fuzz::RequireOneLine("LoadDaemonConfig problem", p);
  });
  return 0;
}
