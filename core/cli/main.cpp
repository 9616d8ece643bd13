// r3pm: offline registration of a scan to a CAD model, and the tools around it.

#include <iostream>
#include <vector>

#include "commands.h"
#include "r3pm/common/error.h"

int main(int argc, char** argv) {
  CLI::App app{"R3PM: register 3-D scans of parts to their CAD models (offline tool)", "r3pm"};
  app.set_version_flag("--version", std::string("r3pm ") + R3PM_VERSION);
  app.require_subcommand(1);
  std::vector<std::pair<CLI::App*, r3pm::cli::Command>> commands;
  auto add = [&](r3pm::cli::Command (*adder)(CLI::App&)) {
    const size_t before = app.get_subcommands({}).size();
    auto command = adder(app);
    commands.emplace_back(app.get_subcommands({})[before], std::move(command));
  };
  add(r3pm::cli::AddRegisterCommand);
  add(r3pm::cli::AddInspectCommand);
  add(r3pm::cli::AddIdentifyCommand);
  add(r3pm::cli::AddSampleCommand);
  add(r3pm::cli::AddInfoCommand);
  add(r3pm::cli::AddPartsCommand);
  add(r3pm::cli::AddSimulateScanCommand);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    for (auto& [sub, run] : commands)
      if (sub->parsed()) return run();
  } catch (const r3pm::Error& e) {
    std::cerr << "r3pm: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "r3pm: error: " << e.what() << "\n";
    return 3;
  }
  return 1;
}
