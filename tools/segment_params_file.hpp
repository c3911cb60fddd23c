// The params.yaml that `armeye learn` writes and `segment` / `eval segment` / `learn` read:
// a map of parameter name -> number (SetSegmentParam keys), validated as a whole.
#pragma once

#include <stdexcept>
#include <string>

#include <yaml-cpp/yaml.h>

#include "armeye/perception/segment.hpp"

namespace armeye::cli {

/// Defaults when path is empty; throws std::runtime_error "<path>: <key>: <problem>".
inline SegmentParams ReadSegmentParamsFile(const std::string& path) {
  SegmentParams p;
  if (path.empty()) return p;
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": cannot read parameters: " + e.what());
  }
  if (!root.IsMap()) throw std::runtime_error(path + ": expected a map of parameter: value");
  for (const auto& kv : root) {
    const std::string key = kv.first.as<std::string>();
    double v = 0;
    try {
      v = kv.second.as<double>();
    } catch (const std::exception&) {
      throw std::runtime_error(path + ": " + key + ": not a number");
    }
    std::string error;
    if (!SetSegmentParam(&p, key, v, &error)) throw std::runtime_error(path + ": " + error);
  }
  std::string error;
  if (!p.IsValid(&error)) throw std::runtime_error(path + ": " + error);
  return p;
}

}  // namespace armeye::cli
