// Helpers shared by the subcommands: env/policy/spec resolution from flags, JSON numbers.
#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <functional>
#include <memory>
#include <string>

#include "advshield/envs/env.h"
#include "advshield/eval/eval_json.h"
#include "advshield/pipeline/pipeline.h"
#include "advshield/policy/policy.h"
#include "advshield/spec/spec.h"

namespace advshield::cli {

/// Flags that select an environment and its safety spec.
struct EnvFlags {
  std::string env;
  std::string env_options;       ///< "k=v,..." for --env-opt.
  std::string spec = "default";  ///< Spec name or text.
  double delta = 1.0;
  std::string semantics = "paper";
};

/// Adds --env, --env-opt, --spec, --delta, --semantics to `app`.
void AddEnvFlags(CLI::App& app, EnvFlags& flags, bool with_spec = true);
/// Builds the env named by the flags (InputError on bad names or options).
std::unique_ptr<Env> MakeEnvFromFlags(const EnvFlags& flags);
/// Parses the spec named by the flags against the env's variables.
Spec MakeSpecFromFlags(const EnvFlags& flags, const EnvSpec& spec);

/// Pipeline options as `run` and `campaign` start from: the report writer the pipeline calls
/// after writing metrics.json (docs/report.md) and this build's trainers (none without libtorch).
PipelineOptions CliPipelineOptions();
/// Prints the headline numbers of a run directory (its metrics.json) to stdout.
void PrintRunSummary(const std::string& dir);

/// Formats "count/total = pct% [lo%, hi%]" for a rate.
std::string FormatRate(int64_t count, int64_t total);

}  // namespace advshield::cli
