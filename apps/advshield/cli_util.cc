#include "cli_util.h"

#include <fmt/format.h>

#include <cmath>

#include "advshield/core/error.h"
#include "advshield/core/stats.h"
#include "advshield/envs/registry.h"

namespace advshield::cli {

void AddEnvFlags(CLI::App& app, EnvFlags& flags, bool with_spec) {
  std::string names;
  for (const auto& e : EnvRegistry()) names += (names.empty() ? "" : ", ") + e.name;
  app.add_option("--env", flags.env, "Environment (" + names + ")")->required();
  app.add_option("--env-opt", flags.env_options, "Env options as key=value,... (see `advshield envs`)");
  if (with_spec) {
    app.add_option("--spec", flags.spec, "Safety spec: 'default', a named spec of the env, or spec text")
        ->capture_default_str();
    app.add_option("--delta", flags.delta, "Robustness of a satisfied equality (the paper's delta)")
        ->capture_default_str();
    app.add_option("--semantics", flags.semantics, "Scoring of <= and >=: paper (literal definition) or stl")
        ->capture_default_str();
  }
}

std::unique_ptr<Env> MakeEnvFromFlags(const EnvFlags& flags) {
  return MakeEnv(flags.env, ParseEnvOptions(flags.env_options));
}

Spec MakeSpecFromFlags(const EnvFlags& flags, const EnvSpec& spec) {
  SpecOptions options;
  options.delta = flags.delta;
  if (flags.semantics == "paper") {
    options.semantics = SpecSemantics::kPaper;
  } else if (flags.semantics == "stl") {
    options.semantics = SpecSemantics::kStl;
  } else {
    ThrowInput("--semantics {} is not accepted; use paper or stl", flags.semantics);
  }
  return Spec::Parse(spec.SpecText(flags.spec), spec.variables, options);
}

std::string FormatRate(int64_t count, int64_t total) {
  const Rate r = ClopperPearson(count, total);
  return fmt::format("{}/{} = {:.2f}% [95% CI {:.2f}%, {:.2f}%]", count, total, 100.0 * r.value, 100.0 * r.lo,
                     100.0 * r.hi);
}

}  // namespace advshield::cli
