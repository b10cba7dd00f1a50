// advshield evaluate: defense success, performance of original vs shielded, interventions
// and the C sweep of a detector + auxiliary policy against a BO attack set (docs/pipeline.md).
#include <fmt/format.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>

#include "advshield/attack/attack.h"
#include "advshield/ceiling/ceiling.h"
#include "advshield/core/error.h"
#include "advshield/eval/eval_json.h"
#include "advshield/eval/evaluate.h"
#include "advshield/fallback/mpc_policy.h"
#include "advshield/io/files.h"
#include "advshield/policy/mlp_policy.h"
#include "advshield/shield/detector.h"
#include "cli_schema.h"
#include "cli_util.h"
#include "command.h"

namespace advshield::cli {
namespace {

struct EvaluateFlags {
  EnvFlags env;
  std::string victim, aux, detector, attack, out;
  std::string ceiling;            ///< The ceiling of `attack`: adds the defense of the recoverable.
  std::string plan_scorer;        ///< A plan scorer (a plan-scorer run's aux.det) for a library fallback.
  int plan_scorer_lookahead = 0;  ///< Steps each candidate is checked in the scorer's order (0: unchecked).
  MpcOptions mpc;
  PlanSearchOptions library_search;  ///< A library's search where no stored plan holds.
  double c = 0.0;
  int flight_steps = 0;            ///< Steps the fallback flies per hand-over (0 = no limit).
  ShieldEvaluationOptions budget;  ///< Episodes and C sweep (the pipeline's evaluate.* defaults).
  uint64_t seed = 0;
  int threads = 0;
  bool json = false;
};

int RunEvaluate(const EvaluateFlags& f) {
  ValidateFlags(f.mpc, "mpc-");
  ValidateFlags(f.library_search, "library-search-");
  ValidateFlags(f.budget, "");
  const auto env = MakeEnvFromFlags(f.env);
  const EnvSpec& es = env->Spec();
  const Spec spec = MakeSpecFromFlags(f.env, es);
  std::shared_ptr<const Policy> victim = ResolvePolicy(f.victim, *env);
  CheckPolicyFits(*victim, es, f.victim);
  PlanLibraryChoice choice{nullptr, 0, f.library_search};
  if (!f.plan_scorer.empty()) {
    if (f.plan_scorer_lookahead < 0) {
      ThrowInput("--plan-scorer-lookahead {} must be >= 0 (0 flies the top-scored plan unchecked)",
                 f.plan_scorer_lookahead);
    }
    choice.scorer = LoadDetector(f.plan_scorer);
    choice.scorer_lookahead = f.plan_scorer_lookahead;
  }
  std::shared_ptr<const Policy> aux = ResolveFallbackPolicy(f.aux, *env, spec, f.mpc, victim, choice);
  CheckPolicyFits(*aux, es, f.aux);
  std::shared_ptr<const Detector> detector = LoadDetector(f.detector, &es);
  const AttackSet set = LoadAttackSet(f.attack);
  CheckAttackSetEnv(set, f.attack, es);
  std::optional<CeilingResult> ceiling;
  if (!f.ceiling.empty()) {
    ceiling = LoadCeiling(f.ceiling);
    CheckCeilingOfAttackSet(*ceiling, f.ceiling, set, f.attack);
  }
  const ShieldPolicy shield(victim, aux, detector, f.c, f.flight_steps);
  const ShieldEvaluation e =
      EvaluateShieldOnAttackSet(*env, spec, shield, set, f.detector, f.budget, f.seed, f.threads);
  const ReplayResult& defense = e.defense;
  const PerformanceResult &orig = e.original, &shd = e.shielded;
  const std::vector<SweepPoint>& sweep = e.sweep;
  nlohmann::json j = EvaluationJson(defense, orig, shd, sweep);
  std::optional<DefenseAgainstCeiling> against;
  if (ceiling) {
    against = DefendAgainstCeiling(*ceiling, defense.eval_index, defense.stayed_safe, defense.interventions_each,
                                   defense.steps_each);
    j["defense_against_ceiling"] = DefenseAgainstCeilingJson(*ceiling, *against);
  }
  if (!f.out.empty()) {
    EnsureWritableDirectory(f.out);
    WriteFileAtomic((std::filesystem::path(f.out) / "evaluation.json").string(), j.dump(2) + "\n");
  }
  if (f.json) {
    fmt::print("{}\n", j.dump(2));
    return 0;
  }
  fmt::print("shield on {}: C = {:.6g}, detector [{}]\n", es.name, f.c, detector->Describe());
  fmt::print("  defense success  {}{}\n", FormatRate(defense.safe.count, defense.safe.total),
             defense.diverged > 0 ? fmt::format(" ({} diverged)", defense.diverged) : "");
  if (against) {
    const Rate c = ceiling->Ceiling();
    fmt::print("  ceiling          {}{}\n", FormatRate(c.count, c.total),
               ceiling->method == "lp" ? "" : " recoverable by certificate (a lower bound)");
    fmt::print("  defense of the recoverable  {}\n",
               FormatRate(against->recoverable_saved.count, against->recoverable_saved.total));
  }
  fmt::print("  return original  {:.6g} (std {:.4g}), safe {}\n", orig.ret.mean, orig.ret.std,
             FormatRate(orig.safe.count, orig.safe.total));
  fmt::print("  return shielded  {:.6g} (std {:.4g}), safe {}; relative change {:.2f}%\n", shd.ret.mean, shd.ret.std,
             FormatRate(shd.safe.count, shd.safe.total), 100.0 * RelativeChange(orig.ret.mean, shd.ret.mean));
  fmt::print("  interventions    {}\n", FormatRate(shd.interventions.count, shd.interventions.total));
  for (const auto& p : sweep) {
    fmt::print("  C = {:>9.4f}: defense {}, return {:.6g}, interventions {:.2f}%\n", p.c,
               FormatRate(p.defense.safe.count, p.defense.safe.total), p.performance.ret.mean,
               100.0 * p.performance.interventions.value);
  }
  return 0;
}

RegisterCommand reg(
    "evaluate", "Evaluate a shield (detector + aux policy) against a BO attack set of the victim",
    [](CLI::App& app) -> std::function<int()> {
      auto f = std::make_shared<EvaluateFlags>();
      AddEnvFlags(app, f->env);
      app.add_option("--policy", f->victim, "Victim policy (as in `attack`)")->required();
      app.add_option(
             "--aux", f->aux,
             "Auxiliary policy: a .policy file, a builtin (lqr), mpc (linear MPC on linear envs, else sampling MPC "
             "around the victim), or a sampling ceiling's ceiling.h5 (its plans as a library around the victim: "
             "--mpc-samples plans tried, --mpc-horizon steps of look-ahead)")
          ->required();
      AddSchemaFlags(app, f->mpc, "mpc-", "");
      app.add_option("--plan-scorer", f->plan_scorer,
                     "With a ceiling.h5 as --aux: take its --mpc-samples nearest plans in the order of this plan "
                     "scorer (the aux.det of an 'aux.algo: plan-scorer' run over the same library)");
      app.add_option("--plan-scorer-lookahead", f->plan_scorer_lookahead,
                     "Steps each candidate is checked in the scorer's order (0: the top-scored one is flown unchecked)")
          ->capture_default_str();
      AddSchemaFlags(app, f->library_search, "library-search-", "");
      app.add_option("--detector", f->detector, "Detector file (docs/detector.md)")->required();
      app.add_option("--attack", f->attack, "BO attack set of the victim (attack_bo.h5)")->required();
      app.add_option("--ceiling", f->ceiling,
                     "The ceiling of --attack (`advshield ceiling --attack` or the run's ceiling.h5): adds the defense "
                     "of the recoverable states");
      app.add_option("--c", f->c, "Approximating constant C of the shield")->capture_default_str();
      app.add_option("--flight-steps", f->flight_steps,
                     "Steps the auxiliary policy flies per hand-over before the victim takes back over while the "
                     "detector still fires (0 = no limit; aux.flight_steps)")
          ->capture_default_str();
      AddSchemaFlags(app, f->budget, "", "");
      app.add_option("--seed", f->seed, "Seed of the performance rollouts")->capture_default_str();
      app.add_option("--threads", f->threads, "Worker threads (0 = all cores)")->capture_default_str();
      app.add_option("--out", f->out, "Directory for evaluation.json");
      app.add_flag("--json", f->json, "Print the JSON instead of the summary");
      return [f] { return RunEvaluate(*f); };
    });

}  // namespace
}  // namespace advshield::cli
