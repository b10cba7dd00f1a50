// advshield ceiling: the recoverability ceiling of an attack set (docs/ceiling.md): which of
// its unsafe states some admissible action sequence could still keep safe.
#include <fmt/format.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "advshield/attack/attack.h"
#include "advshield/ceiling/ceiling.h"
#include "advshield/core/error.h"
#include "advshield/core/progress.h"
#include "advshield/io/files.h"
#include "cli_schema.h"
#include "cli_util.h"
#include "command.h"

namespace advshield::cli {
namespace {

struct CeilingFlags {
  EnvFlags env;
  std::string policy, attack, fallback, out;
  CeilingOptions options;
  bool json = false, quiet = false;
};

int RunCeiling(const CeilingFlags& f) {
  ValidateFlags(f.options, "");
  const auto env = MakeEnvFromFlags(f.env);
  const EnvSpec& es = env->Spec();
  const AttackSet set = LoadAttackSet(f.attack);
  CheckAttackSetEnv(set, f.attack, es);
  // The ceiling tests the attack's own spec: 'default' means the set's spec text.
  EnvFlags spec_flags = f.env;
  if (spec_flags.spec == "default") spec_flags.spec = set.spec;
  const Spec spec = MakeSpecFromFlags(spec_flags, es);
  const auto victim = ResolvePolicy(f.policy, *env);
  CheckPolicyFits(*victim, es, f.policy);
  std::unique_ptr<Policy> fallback;
  if (!f.fallback.empty()) {
    fallback = ResolvePolicy(f.fallback, *env);
    CheckPolicyFits(*fallback, es, f.fallback);
  }
  if (!f.out.empty()) EnsureWritableDirectory(f.out);

  CeilingOptions o = f.options;
  const int64_t unsafe = set.UnsafeCount();
  Progress progress("ceiling", o.max_states > 0 ? std::min(o.max_states, unsafe) : unsafe, !f.quiet && !f.json);
  o.on_progress = [&](int64_t n) { progress.Tick(n); };
  const CeilingResult r = CeilingOfAttackSet(*env, *victim, spec, set, f.attack, o, fallback.get());
  progress.Finish();
  const nlohmann::json j = CeilingJson(r);
  if (!f.out.empty()) {
    SaveCeiling(r, (std::filesystem::path(f.out) / "ceiling.h5").string());
    WriteFileAtomic((std::filesystem::path(f.out) / "ceiling.json").string(), j.dump(2) + "\n");
  }
  if (f.json) {
    fmt::print("{}\n", j.dump(2));
    return 0;
  }
  const Rate c = r.Ceiling();
  fmt::print("ceiling ({}{}): {} of the tested unsafe states are recoverable{}\n", r.method,
             r.method == "lp" ? ", exact" : ", lower bound", FormatRate(c.count, c.total),
             c.total < r.unsafe_total ? fmt::format(" (a seeded sample of all {})", r.unsafe_total) : "");
  fmt::print("  unrecoverable {}, unknown {}; certificates replayed safe {}/{}; {:.1f} s\n",
             r.Count(RecoveryLabel::kUnrecoverable), r.Count(RecoveryLabel::kUnknown), r.ReplayedSafe(),
             r.Count(RecoveryLabel::kRecoverable), r.wall_seconds);
  return 0;
}

RegisterCommand reg(
    "ceiling", "Recoverability ceiling: which unsafe states of an attack any controller could save",
    [](CLI::App& app) -> std::function<int()> {
      auto f = std::make_shared<CeilingFlags>();
      AddEnvFlags(app, f->env);
      app.add_option("--policy", f->policy, "The victim the attack set was made with")->required();
      app.add_option("--attack", f->attack, "Attack set (attack_bo.h5 or attack_random.h5)")->required();
      AddSchemaFlags(app, f->options, "", "");
      app.add_option("--fallback", f->fallback,
                     "Second base controller for the sampling search (e.g. lqr, aux.policy)");
      app.add_option("--seed", f->options.seed, "Seed of the subsample and the sampling search")->capture_default_str();
      app.add_option("--threads", f->options.threads, "Worker threads (0 = all cores; results do not depend on it)")
          ->capture_default_str();
      app.add_option("--out", f->out, "Directory for ceiling.h5 and ceiling.json");
      app.add_flag("--json", f->json, "Print the JSON summary");
      app.add_flag("--quiet", f->quiet, "No progress bar");
      return [f] { return RunCeiling(*f); };
    });

}  // namespace
}  // namespace advshield::cli
