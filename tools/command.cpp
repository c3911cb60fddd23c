#include "command.hpp"

#include <iostream>
#include <map>

namespace armeye::cli {

namespace {
std::vector<CommandSpec>& Registry() {
  static std::vector<CommandSpec> commands;
  return commands;
}
}  // namespace

bool RegisterCommand(CommandSpec spec) {
  Registry().push_back(std::move(spec));
  return true;
}

const std::vector<CommandSpec>& Commands() {
  return Registry();
}

void PrintJson(const nlohmann::json& j) {
  std::cout << DumpJson(j, 2) << std::endl;
}

std::string DumpJson(const nlohmann::json& j, int indent) {
  return j.dump(indent, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::string GroupDescription(const std::string& group) {
  static const std::map<std::string, std::string> groups = {
      {"eval", "Score results against a scan's ground truth"},
      {"sim", "Simulated world and hardware"},
  };
  const auto it = groups.find(group);
  return it == groups.end() ? group + " commands" : it->second;
}

}  // namespace armeye::cli
