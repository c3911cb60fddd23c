#include "armeye/io/segment_params_io.hpp"

#include <stdexcept>

#include <yaml-cpp/yaml.h>

namespace armeye {

SegmentParams ReadSegmentParamsFile(const std::string& path) {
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

}  // namespace armeye
