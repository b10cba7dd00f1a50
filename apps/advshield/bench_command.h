// `advshield bench X` subcommands: each cmd_bench_*.cc (or cmd_bench.cc) registers one with a
// static RegisterBenchCommand, exactly like the top-level commands in command.h.
#pragma once

#include <vector>

#include "command.h"

namespace advshield::cli {

/// All registered `bench` subcommands.
std::vector<CommandInfo>& BenchCommands();

struct RegisterBenchCommand {
  RegisterBenchCommand(std::string name, std::string help, CommandSetup setup) {
    BenchCommands().push_back({std::move(name), std::move(help), std::move(setup)});
  }
};

}  // namespace advshield::cli
