// JSON encodings shared by the CLI, the evaluation and the daemon.
//
// Handle box schema (gt/handle.json and every handle finder's output):
//   {"found": true, "center_base_m": [x, y, z], "axes_base": [[long], [second], [normal]],
//    "size_m": [a, b, c]}
#pragma once

#include <filesystem>

#include <nlohmann/json.hpp>

#include "armeye/core/scan.hpp"

namespace armeye {

nlohmann::json HandleToJson(const HandleTruth& handle);
/// Throws std::runtime_error naming the missing or malformed key.
HandleTruth HandleFromJson(const nlohmann::json& j);
HandleTruth ReadHandleJson(const std::filesystem::path& path);
void WriteJsonFile(const std::filesystem::path& path, const nlohmann::json& j);
nlohmann::json ReadJsonFile(const std::filesystem::path& path);

}  // namespace armeye
