// The `chorus` command line: one binary, one subcommand per job (see README.md).
#include <algorithm>
#include <iostream>

#include "chorus/common/log.h"
#include "command.h"

namespace chorus::app {

std::vector<Command>& Registry() {
  static std::vector<Command> commands;
  return commands;
}

int Fail(const std::string& command, const std::string& reason) {
  std::cerr << "chorus " << command << ": " << reason << std::endl;
  return 1;
}

}  // namespace chorus::app

int main(int argc, char** argv) {
  using namespace chorus::app;
  CLI::App app{"Chorus: distributed multi-robot visual SLAM"};
  app.require_subcommand(1);
  std::string log_level = "warn";
  app.add_option("--log-level", log_level, "trace|debug|info|warn|error|off")
      ->capture_default_str();
  auto& commands = Registry();
  std::sort(commands.begin(), commands.end(),
            [](const Command& a, const Command& b) { return a.name < b.name; });
  std::vector<std::pair<CLI::App*, std::function<int()>>> runs;
  for (const Command& c : commands) {
    CLI::App* sub = app.add_subcommand(c.name, c.description);
    runs.emplace_back(sub, c.setup(*sub));
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  if (!chorus::SetLogLevel(log_level)) return Fail("", "unknown log level '" + log_level + "'");
  for (auto& [sub, run] : runs) {
    if (sub->parsed()) {
      try {
        return run();
      } catch (const std::exception& e) {
        return Fail(sub->get_name(), std::string("unexpected error: ") + e.what());
      }
    }
  }
  return Fail("", "no subcommand");
}
