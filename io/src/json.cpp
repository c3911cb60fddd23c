#include "armeye/io/json.hpp"

#include <fstream>
#include <stdexcept>

namespace armeye {
namespace {
Eigen::Vector3d Vec3(const nlohmann::json& j, const char* key) {
  if (!j.contains(key)) throw std::runtime_error(std::string(key) + ": missing");
  const auto& a = j.at(key);
  if (!a.is_array() || a.size() != 3)
    throw std::runtime_error(std::string(key) + ": expected 3 numbers");
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    if (!a[static_cast<std::size_t>(i)].is_number())
      throw std::runtime_error(std::string(key) + ": expected 3 numbers");
    v[i] = a[static_cast<std::size_t>(i)].get<double>();
  }
  return v;
}
}  // namespace

nlohmann::json HandleToJson(const HandleTruth& h) {
  nlohmann::json j;
  j["found"] = h.found;
  const auto& b = h.box;
  j["center_base_m"] = {b.center_m.x(), b.center_m.y(), b.center_m.z()};
  j["axes_base"] = nlohmann::json::array();
  for (int r = 0; r < 3; ++r) j["axes_base"].push_back({b.axes(r, 0), b.axes(r, 1), b.axes(r, 2)});
  j["size_m"] = {b.size_m.x(), b.size_m.y(), b.size_m.z()};
  return j;
}

HandleTruth HandleFromJson(const nlohmann::json& j) {
  if (!j.is_object()) throw std::runtime_error("expected a JSON object");
  HandleTruth h;
  if (!j.contains("found") || !j.at("found").is_boolean())
    throw std::runtime_error("found: missing or not a boolean");
  h.found = j.at("found").get<bool>();
  if (!h.found) return h;
  h.box.center_m = Vec3(j, "center_base_m");
  h.box.size_m = Vec3(j, "size_m");
  if (!j.contains("axes_base") || !j.at("axes_base").is_array() || j.at("axes_base").size() != 3)
    throw std::runtime_error("axes_base: expected 3 axes");
  for (int r = 0; r < 3; ++r) {
    nlohmann::json row = {{"a", j.at("axes_base")[static_cast<std::size_t>(r)]}};
    h.box.axes.row(r) = Vec3(row, "a").transpose();
  }
  if ((h.box.axes * h.box.axes.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() >
      1e-3)
    throw std::runtime_error("axes_base: axes are not orthonormal");
  return h;
}

nlohmann::json ReadJsonFile(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path.string() + ": cannot open");
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(path.string() + ": invalid JSON: " + e.what());
  }
}

HandleTruth ReadHandleJson(const std::filesystem::path& path) {
  const nlohmann::json j = ReadJsonFile(path);
  try {
    return HandleFromJson(j);
  } catch (const std::exception& e) {
    throw std::runtime_error(path.string() + ": " + e.what());
  }
}

void WriteJsonFile(const std::filesystem::path& path, const nlohmann::json& j) {
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::trunc);
  if (!out) throw std::runtime_error(path.string() + ": cannot open for writing");
  out << j.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
  if (!out) throw std::runtime_error(path.string() + ": short write");
}

}  // namespace armeye
