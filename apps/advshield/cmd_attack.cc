// advshield attack: random or BO attack on a victim, writing an AttackSet and metrics.json.
#include <fmt/format.h>

#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "advshield/attack/attack.h"
#include "advshield/attack/attack_runner.h"
#include "advshield/core/error.h"
#include "advshield/core/parse.h"
#include "advshield/core/progress.h"
#include "advshield/io/files.h"
#include "cli_schema.h"
#include "cli_util.h"
#include "command.h"

namespace advshield::cli {
namespace {

struct AttackFlags {
  EnvFlags env;
  std::string policy;
  AttackRequest request;
  std::string method = "random";  ///< random, bo (GP-EI), turbo or hesbo (a BO attack with TuRBO or HeSBO).
  std::string filter;
  double eps = 0.0;
  bool eps_from_initial_set = false;
  std::string out;
  bool quiet = false;
};

int RunAttackCommand(AttackFlags& f) {
  const auto env = MakeEnvFromFlags(f.env);
  const EnvSpec& es = env->Spec();
  const Spec spec = MakeSpecFromFlags(f.env, es);
  const auto policy = ResolvePolicy(f.policy, *env);
  CheckPolicyFits(*policy, es, f.policy);
  const Names filter = f.filter.empty() ? es.default_filter : Split(f.filter, ',');
  f.request.box = AttackBox(es, filter, f.eps, f.eps_from_initial_set, FlagSpelling(""));
  cli::ValidateFlags(f.request.options, "");
  SetAttackMethod(f.request, f.method, FlagSpelling(""));
  if (f.request.method == "bo") bo::CheckBoOptions(f.request.bo, "flags", FlagSpelling(""));
  ValidateAttackRequest(f.request, es);
  EnsureWritableDirectory(f.out);

  const NominalTrajectory nominal = MakeNominal(*env, *policy, spec, f.request.options.seed, f.request.nominal_draws);
  Progress progress(f.request.method + " attack", AttackWorkUnits(f.request, nominal), !f.quiet);
  f.request.options.on_progress = [&progress](int64_t n) { progress.Tick(n); };
  const AttackRun run = RunAttack(*env, *policy, spec, nominal, f.request);
  const AttackSet& set = run.set;
  progress.Finish();

  const std::string h5 = (std::filesystem::path(f.out) / ("attack_" + set.method + ".h5")).string();
  SaveAttackSet(set, h5);
  if (run.stage1) {
    SaveAttackSet(*run.stage1, (std::filesystem::path(f.out) / ("attack_" + set.method + "_all_dims.h5")).string());
    WriteFileAtomic((std::filesystem::path(f.out) / "features.json").string(), FeaturesJson(run, f.request.features));
  }
  const std::string metrics_path = (std::filesystem::path(f.out) / "metrics.json").string();
  nlohmann::json metrics = nlohmann::json::object();
  if (std::filesystem::exists(metrics_path)) {
    try {
      metrics = nlohmann::json::parse(ReadFile(metrics_path));
    } catch (const nlohmann::json::exception&) {
      ThrowInput("'{}' exists but is not JSON; move it away or choose another --out", metrics_path);
    }
  }
  metrics["attack_" + set.method] = nlohmann::json::parse(AttackMetricsJson(set));
  if (run.stage1) metrics["attack_" + set.method + "_all_dims"] = nlohmann::json::parse(AttackMetricsJson(*run.stage1));
  WriteFileAtomic(metrics_path, metrics.dump(2) + "\n");

  fmt::print("{} attack on {} ({}), {} dims, nominal return {:.6g} after {} draw(s)\n", set.method, es.name,
             policy->Describe(), set.box.Dim(), nominal.ret, nominal.draws);
  if (run.stage1) {
    fmt::print("stage 1 (all {} dims): unsafe {}\n", run.stage1->box.Dim(),
               FormatRate(run.stage1->UnsafeCount(), static_cast<int64_t>(run.stage1->evals.size())));
    fmt::print("dim importance:");
    for (int j = 0; j < run.stage1->box.Dim(); ++j)
      fmt::print(" {}={:.3f}", run.stage1->box.names[j], run.importance[j]);
    fmt::print("\nstage 2 keeps:");
    for (const auto& n : set.box.names) fmt::print(" {}", n);
    fmt::print("\n");
  }
  fmt::print("unsafe: {}  diverged: {}\nenv steps: {}  wall {:.2f} s  cpu {:.2f} s\nwrote {} and {}\n",
             FormatRate(set.UnsafeCount(), static_cast<int64_t>(set.evals.size())), set.DivergedCount(), set.env_steps,
             set.wall_seconds, set.cpu_seconds, h5, metrics_path);
  return 0;
}

RegisterCommand reg(
    "attack", "Find natural adversarial states of a victim (random or BO attack)",
    [](CLI::App& app) -> std::function<int()> {
      auto f = std::make_shared<AttackFlags>();
      AddEnvFlags(app, f->env);
      app.add_option("--policy", f->policy, "Victim: a builtin, zero, random or a policy file")->required();
      app.add_option("--method", f->method,
                     "random, bo (GP-EI, the paper's), turbo (trust-region BO) or hesbo (GP-EI in a random embedding)")
          ->capture_default_str();
      app.add_option("--eps", f->eps, "L-inf radius of the perturbation box (> 0)");
      app.add_flag("--eps-from-initial-set", f->eps_from_initial_set,
                   "Radius per dim = half-width of the env's initial set (the paper's '*')");
      app.add_option("--filter", f->filter, "Attack dims, comma-separated (default: the env's filter)");
      app.add_option("--samples", f->request.samples, "Random attack: number of samples")->capture_default_str();
      app.add_option("--stride", f->request.stride, "BO attack: attack every s-th nominal state")
          ->capture_default_str();
      app.add_option("--features", f->request.features,
                     "Two-stage attack keeping top-k:K or top-pct:P dims ranked by a random forest");
      AddSchemaFlags(app, f->request.bo, "", "BO: ", {"method"});
      AddSchemaFlags(app, f->request.options, "", "");
      app.add_option("--nominal-draws", f->request.nominal_draws, "Initial states to try for a safe nominal trajectory")
          ->capture_default_str();
      app.add_option("--threads", f->request.options.threads, "Worker threads (0 = all cores)")->capture_default_str();
      app.add_option("--seed", f->request.options.seed, "Seed")->required();
      app.add_option("--out", f->out, "Output directory")->required();
      app.add_flag("--quiet", f->quiet, "No progress bar");
      return [f] { return RunAttackCommand(*f); };
    });

}  // namespace
}  // namespace advshield::cli
