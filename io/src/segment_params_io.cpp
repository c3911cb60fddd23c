#include "armeye/io/segment_params_io.hpp"

#include <stdexcept>

#include <yaml-cpp/yaml.h>

namespace armeye {
namespace {

// Reads a YAML map of key: number from `path` over `*values` with `set(values, key, v, &error)`,
// then checks the whole with `values->IsValid`. Throws "<path>: <problem>".
template <typename T, typename Set>
void ReadKeyValueFile(const std::string& path, T* values, Set set) {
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
    if (!set(values, key, v, &error)) throw std::runtime_error(path + ": " + error);
  }
  std::string error;
  if (!values->IsValid(&error)) throw std::runtime_error(path + ": " + error);
}

}  // namespace

SegmentParams ReadSegmentParamsFile(const std::string& path) {
  SegmentParams p;
  if (!path.empty()) ReadKeyValueFile(path, &p, SetSegmentParam);
  return p;
}

OneClickOptions ReadOneClickOptionsFile(const std::string& path) {
  OneClickOptions o;
  if (!path.empty()) ReadKeyValueFile(path, &o, SetOneClickOption);
  return o;
}

}  // namespace armeye
