// Subcommand registration: each cmd_*.cc file registers itself with a static
// RegisterCommand object, so adding a subcommand touches no other file.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

namespace advshield::cli {

/// Adds the subcommand's options to `app` and returns the function that runs it
/// (returning the process exit code). Options must be bound to storage that outlives
/// the call (e.g. a shared_ptr captured by the returned function).
using CommandSetup = std::function<std::function<int()>(CLI::App& app)>;

struct CommandInfo {
  std::string name;
  std::string help;
  CommandSetup setup;
};

/// All registered subcommands.
std::vector<CommandInfo>& Commands();

struct RegisterCommand {
  RegisterCommand(std::string name, std::string help, CommandSetup setup) {
    Commands().push_back({std::move(name), std::move(help), std::move(setup)});
  }
};

}  // namespace advshield::cli
