// The params.yaml reader of `segment`, `eval segment` and `learn`: now in armeye_io
// (armeye/io/segment_params_io.hpp, shared with armeyed); this name stays for the commands.
// Also the command-line overrides of the chapter-3 parameters (--seeds, --set key=value).
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "armeye/io/segment_params_io.hpp"

namespace armeye::cli {

using armeye::ReadOneClickOptionsFile;
using armeye::ReadSegmentParamsFile;

struct SegmentOverrides {
  std::string seeds;              ///< "", "contours" or "plane"
  std::vector<std::string> sets;  ///< key=value (keys of params.yaml)
};

/// "key=value" of a command-line override -> key and value; throws "<flag> <kv>: expected
/// key=value" or "...: value is not a number".
inline double ParseKeyValue(const std::string& flag, const std::string& kv, std::string* key) {
  const std::size_t eq = kv.find('=');
  if (eq == std::string::npos || eq == 0)
    throw std::runtime_error(flag + " " + kv + ": expected key=value");
  double v = 0;
  try {
    std::size_t used = 0;
    v = std::stod(kv.substr(eq + 1), &used);
    if (used != kv.size() - eq - 1) throw std::invalid_argument("trailing");
  } catch (const std::exception&) {
    throw std::runtime_error(flag + " " + kv + ": value is not a number");
  }
  *key = kv.substr(0, eq);
  return v;
}

/// Adds --seeds and --set to a command.
inline void AddSegmentOverrideOptions(CLI::App& app, SegmentOverrides* o) {
  app.add_option("--seeds", o->seeds,
                 "Seed method: plane (supporting plane, default) or contours (thesis 3.3); "
                 "params.yaml key seed_method")
      ->check(CLI::IsMember({"plane", "contours"}));
  app.add_option("--set", o->sets,
                 "Override one chapter-3 parameter, key=value (any params.yaml key; repeatable)");
}

/// params.yaml (empty path = defaults) with the overrides applied; throws a one-line
/// std::runtime_error on a malformed or invalid override.
inline SegmentParams ReadSegmentParams(const std::string& path, const SegmentOverrides& o) {
  SegmentParams p = ReadSegmentParamsFile(path);
  std::string error;
  if (o.seeds == "plane") p.seed_method = SeedMethod::kPlane;
  if (o.seeds == "contours") p.seed_method = SeedMethod::kContours;
  for (const std::string& kv : o.sets) {
    std::string key;
    const double v = ParseKeyValue("--set", kv, &key);
    if (!SetSegmentParam(&p, key, v, &error))
      throw std::runtime_error("--set " + kv + ": " + error);
  }
  if (!p.IsValid(&error)) throw std::runtime_error(error);
  return p;
}

}  // namespace armeye::cli
