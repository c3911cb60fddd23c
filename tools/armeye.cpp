// armeye: the command-line front end. Subcommands register themselves (command.hpp).
#include <algorithm>
#include <exception>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>

#include "armeye/core/heap.hpp"
#include "command.hpp"

int main(int argc, char** argv) {
  using namespace armeye::cli;
  // Suites reconstruct scan after scan: reuse the pages instead of re-faulting (core/heap.hpp).
  armeye::RetainHeapForReuse();
  CLI::App app{"armeye: see what a mobile manipulator must grasp (door handles, unknown objects)",
               "armeye"};
  app.require_subcommand(1);
  app.set_help_all_flag("--help-all", "Show help for every command");

  std::vector<CommandSpec> specs = Commands();
  std::sort(specs.begin(), specs.end(),
            [](const CommandSpec& a, const CommandSpec& b) { return a.path < b.path; });
  std::map<std::string, CLI::App*> groups;
  std::vector<std::unique_ptr<Run>> runs;
  Run* chosen = nullptr;
  for (const CommandSpec& spec : specs) {
    CLI::App* parent = &app;
    std::string name = spec.path;
    if (const auto space = spec.path.find(' '); space != std::string::npos) {
      const std::string group = spec.path.substr(0, space);
      name = spec.path.substr(space + 1);
      auto [it, fresh] = groups.try_emplace(group, nullptr);
      if (fresh) {
        it->second = app.add_subcommand(group, GroupDescription(group));
        it->second->require_subcommand(1);
      }
      parent = it->second;
    }
    CLI::App* sub = parent->add_subcommand(name, spec.description);
    runs.push_back(std::make_unique<Run>());
    Run* run = runs.back().get();
    spec.setup(*sub, *run);
    sub->callback([run, &chosen] { chosen = run; });
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  if (chosen == nullptr || !*chosen) {
    std::cerr << "armeye: error: no command to run\n";
    return 2;
  }
  try {
    return (*chosen)();
  } catch (const std::exception& e) {
    std::string what = e.what();
    std::replace(what.begin(), what.end(), '\n', ' ');
    std::cerr << "armeye: error: " << what << "\n";
    return 1;
  }
}
