// advshield command-line program: a thin layer over the library. Each subcommand lives in
// its own cmd_*.cc and registers itself (command.h).
#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>
#include <map>
#include <memory>

#include "advshield/core/cluster.h"
#include "advshield/core/error.h"
#include "command.h"

namespace advshield::cli {

std::vector<CommandInfo>& Commands() {
  static std::vector<CommandInfo> commands;
  return commands;
}

}  // namespace advshield::cli

namespace {

// "advshield", or "advshield (rank R of N)" on the ranks of an MPI job other than 0.
std::string Program() {
  using namespace advshield;
  return cluster::Rank() == 0 ? "advshield"
                              : fmt::format("advshield (rank {} of {})", cluster::Rank(), cluster::Size());
}

int RunProgram(int argc, char** argv) {
  using namespace advshield;
  CLI::App app{"advshield: natural adversarial states and shields for learning-enabled controllers"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("advshield ") + ADVSHIELD_VERSION);
  std::map<CLI::App*, std::function<int()>> runners;
  for (auto& c : cli::Commands()) {
    CLI::App* sub = app.add_subcommand(c.name, c.help);
    runners[sub] = c.setup(*sub);
  }
  if (argc > 1 && argv[1][0] != '-') {
    bool known = false;
    std::string names;
    for (const auto& c : cli::Commands()) {
      known = known || c.name == argv[1];
      names += (names.empty() ? "" : ", ") + c.name;
    }
    if (!known) {
      std::fprintf(stderr, "%s: error: unknown command '%s'; available: %s\n", Program().c_str(), argv[1],
                   names.c_str());
      return 2;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return 2;
  } catch (const InputError& e) {
    std::fprintf(stderr, "%s: error: %s\n", Program().c_str(), e.what());
    return 2;
  }
  try {
    for (auto& [sub, run] : runners) {
      if (sub->parsed() && run) return run();
    }
    std::fprintf(stderr, "%s: error: no subcommand given; see advshield --help\n", Program().c_str());
    return 2;
  } catch (const InputError& e) {
    std::fprintf(stderr, "%s: error: %s\n", Program().c_str(), e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: failed: %s\n", Program().c_str(), e.what());
    return 1;
  }
}

}  // namespace

int main(int argc, char** argv) {
  using namespace advshield;
  std::unique_ptr<cluster::Session> session;
  try {
    session = std::make_unique<cluster::Session>(&argc, &argv);
  } catch (const InputError& e) {
    std::fprintf(stderr, "advshield: error: %s\n", e.what());
    return 2;
  }
  const int code = RunProgram(argc, argv);
  // One failed rank ends the job: the others would wait for it forever.
  if (code != 0 && cluster::Size() > 1) cluster::Abort(code);
  return code;
}
