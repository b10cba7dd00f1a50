// advshield ceiling: the recoverability ceiling of an attack set (docs/ceiling.md): which of
// its unsafe states some admissible action sequence could still keep safe.
#include <fmt/format.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>

#include "advshield/attack/attack.h"
#include "advshield/ceiling/ceiling.h"
#include "advshield/core/error.h"
#include "advshield/core/progress.h"
#include "advshield/io/files.h"
#include "advshield/io/json_schema.h"
#include "advshield/io/slot_journal.h"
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
  int64_t abort_after = 0;  ///< Testing: _Exit(3) once this many states are journalled.
};

// What the journal's records depend on: the code, the env and spec, the victim, the attack
// set and the fallback (their files' contents, or the built-in name), the options and the seed.
std::string CeilingJournalKey(const CeilingFlags& f, const EnvSpec& es, const Spec& spec) {
  const auto content = [](const std::string& name) {
    return std::filesystem::is_regular_file(name) ? HashFileHex(name) : name;
  };
  const nlohmann::json what = {{"code", kCeilingCodeVersion},     {"env", es.name},
                               {"env_options", es.options},       {"spec", spec.Text()},
                               {"victim", content(f.policy)},     {"attack", content(f.attack)},
                               {"fallback", content(f.fallback)}, {"options", schema::ToJson(f.options)},
                               {"seed", f.options.seed}};
  return HexDigest(HashBytes(what.dump()));
}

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
  // With --out, every finished state goes to DIR/ceiling.journal, so a killed run resumes.
  std::optional<SlotJournal> journal;
  if (!f.out.empty()) {
    const std::string path = (std::filesystem::path(f.out) / "ceiling.journal").string();
    journal.emplace(path, CeilingJournalKey(f, es, spec));
    if (journal->Loaded() > 0 && !f.json)
      fmt::print("ceiling: resuming, {} states already in {}\n", journal->Loaded(), path);
    o.journal = &*journal;
  }
  Progress progress("ceiling", o.max_states > 0 ? std::min(o.max_states, unsafe) : unsafe, !f.quiet && !f.json);
  std::atomic<int64_t> finished = 0;  // the workers report in parallel
  o.on_progress = [&](int64_t n) {
    progress.Tick(n);
    // A kill at a known point (resume tests): each state is journalled before it is counted.
    if (f.abort_after > 0 && (finished += n) >= f.abort_after) std::_Exit(3);
  };
  const CeilingResult r = CeilingOfAttackSet(*env, *victim, spec, set, f.attack, o, fallback.get());
  progress.Finish();
  const nlohmann::json j = CeilingJson(r);
  if (!f.out.empty()) {
    SaveCeiling(r, (std::filesystem::path(f.out) / "ceiling.h5").string());
    WriteFileAtomic((std::filesystem::path(f.out) / "ceiling.json").string(), j.dump(2) + "\n");
    journal->Remove();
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
      app.add_option("--abort-after-states", f->abort_after, "Testing: exit(3) after this many states")->group("");
      return [f] { return RunCeiling(*f); };
    });

}  // namespace
}  // namespace advshield::cli
