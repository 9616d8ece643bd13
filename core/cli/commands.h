#pragma once
// Subcommands of the offline `r3pm` tool. Each adds itself to the CLI11 app and
// returns the function to run when it was chosen.

#include <CLI/CLI.hpp>
#include <functional>

namespace r3pm::cli {

using Command = std::function<int()>;

Command AddRegisterCommand(CLI::App& app);
Command AddSampleCommand(CLI::App& app);
Command AddInfoCommand(CLI::App& app);
Command AddPartsCommand(CLI::App& app);
Command AddSimulateScanCommand(CLI::App& app);
Command AddInspectCommand(CLI::App& app);
Command AddIdentifyCommand(CLI::App& app);

}  // namespace r3pm::cli
