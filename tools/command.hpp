// The armeye CLI's command registry. A command file defines a setup function and registers it:
//
//   namespace { void SetupInfo(CLI::App& app, armeye::cli::Run& run) {...} }
//   ARMEYE_COMMAND("info", "Describe a scan", SetupInfo);
//   ARMEYE_COMMAND("eval depth", "Score a depth map", SetupEvalDepth);   // nested under "eval"
//
// setup adds options to `app` and sets `run` to the action. The action returns the process exit
// code; it may throw, and main prints the exception as one line on stderr and exits 1.
#pragma once

#include <functional>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

namespace armeye::cli {

using Run = std::function<int()>;
using Setup = std::function<void(CLI::App& app, Run& run)>;

struct CommandSpec {
  std::string path;  ///< "info" or "group name", e.g. "eval depth"
  std::string description;
  Setup setup;
};

bool RegisterCommand(CommandSpec spec);
const std::vector<CommandSpec>& Commands();

/// Prints one JSON object on stdout (for --json).
void PrintJson(const nlohmann::json& j);
/// j serialised; bytes that are not UTF-8 (a request id another DDS node sent) become U+FFFD
/// instead of making nlohmann::json throw. indent < 0: one line.
std::string DumpJson(const nlohmann::json& j, int indent = -1);

/// Group descriptions for nested commands ("eval", "sim", ...).
std::string GroupDescription(const std::string& group);

}  // namespace armeye::cli

#define ARMEYE_CONCAT_INNER(a, b) a##b
#define ARMEYE_CONCAT(a, b) ARMEYE_CONCAT_INNER(a, b)
#define ARMEYE_COMMAND(path, description, setup)                          \
  static const bool ARMEYE_CONCAT(armeye_command_registered_, __LINE__) = \
      ::armeye::cli::RegisterCommand({path, description, setup})
