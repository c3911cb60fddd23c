// Name -> scalar member tables behind the parameter files (SetSegmentParam, SetOneClickOption):
// one key per double, int or bool member, set from a number with the checks every table shares.
#pragma once

#include <cmath>
#include <string>
#include <utility>
#include <vector>

namespace armeye::param_detail {

/// One scalar parameter: exactly one of d, i, b points at the member.
struct ParamRef {
  const char* key;
  double* d;
  int* i;
  bool* b;
};

/// Sets the member named `key` from `value`: finite; integral for int members; non-zero = true.
/// False with "<label>: <key>: <problem>" (or "unknown key") in *error (may be null).
inline bool SetParam(const std::vector<ParamRef>& refs, const std::string& label,
                     const std::string& key, double value, std::string* error) {
  for (const ParamRef& r : refs) {
    if (key != r.key) continue;
    if (!std::isfinite(value)) {
      if (error) *error = label + ": " + key + ": not a finite number";
      return false;
    }
    if (r.d) {
      *r.d = value;
    } else if (r.i) {
      if (value != std::floor(value) || std::abs(value) > 1e9) {
        if (error) *error = label + ": " + key + ": expected an integer";
        return false;
      }
      *r.i = static_cast<int>(value);
    } else {
      *r.b = value != 0.0;
    }
    return true;
  }
  if (error) *error = label + ": unknown key '" + key + "'";
  return false;
}

/// Every member's key and value, in table order (bools as 0 / 1).
inline std::vector<std::pair<std::string, double>> KeyValues(const std::vector<ParamRef>& refs) {
  std::vector<std::pair<std::string, double>> out;
  out.reserve(refs.size());
  for (const ParamRef& r : refs)
    out.emplace_back(r.key, r.d ? *r.d : r.i ? static_cast<double>(*r.i) : (*r.b ? 1.0 : 0.0));
  return out;
}

}  // namespace armeye::param_detail
