// advshield transfer: the transferability matrix of adversarial states between victims of
// one env (docs/pipeline.md "Transferability"): entry (i, j) is the fraction of victim i's
// unsafe BO states that are also unsafe under victim j.
#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "advshield/attack/attack.h"
#include "advshield/core/error.h"
#include "advshield/core/parse.h"
#include "advshield/eval/eval_json.h"
#include "advshield/eval/evaluate.h"
#include "advshield/io/files.h"
#include "cli_util.h"
#include "command.h"

namespace advshield::cli {
namespace {

struct TransferFlags {
  EnvFlags env;
  std::string victims, attacks, names, out;
  int threads = 0;
};

int RunTransfer(const TransferFlags& f) {
  const auto env = MakeEnvFromFlags(f.env);
  const EnvSpec& es = env->Spec();
  const Spec spec = MakeSpecFromFlags(f.env, es);
  const Names victim_args = Split(f.victims, ',');
  const Names attack_paths = Split(f.attacks, ',');
  Names names = f.names.empty() ? victim_args : Split(f.names, ',');
  if (victim_args.size() < 2) ThrowInput("--victims needs at least two policies, comma-separated");
  if (attack_paths.size() != victim_args.size() || names.size() != victim_args.size()) {
    ThrowInput("--victims has {} entries but --attacks {} and --names {}; give one attack set (and name) per victim",
               victim_args.size(), attack_paths.size(), names.size());
  }
  const size_t n = victim_args.size();
  std::vector<std::unique_ptr<Policy>> victims;
  std::vector<AttackSet> sets;
  std::vector<NominalTrajectory> nominals;
  for (size_t i = 0; i < n; ++i) {
    victims.push_back(ResolvePolicy(victim_args[i], *env));
    CheckPolicyFits(*victims.back(), es, victim_args[i]);
    sets.push_back(LoadAttackSet(attack_paths[i]));
    if (sets.back().env != es.name) {
      ThrowInput("'{}' was made on env '{}', not '{}'", attack_paths[i], sets.back().env, es.name);
    }
    nominals.push_back(ReplayNominal(*env, *victims.back(), spec, sets.back()));
  }
  nlohmann::json matrix = nlohmann::json::array();
  fmt::print("transferability on {} (row: attacked victim, column: victim replayed; unsafe fraction)\n", es.name);
  for (size_t i = 0; i < n; ++i) {
    nlohmann::json row = nlohmann::json::array();
    fmt::print("  {:<24}", names[i]);
    for (size_t j = 0; j < n; ++j) {
      const ReplayResult r = ReplayUnsafe(*env, *victims[j], spec, nominals[i], sets[i], f.threads);
      row.push_back(RateJson(r.unsafe));
      fmt::print(" {:>8.2f}% ({}/{})", 100.0 * r.unsafe.value, r.unsafe.count, r.unsafe.total);
    }
    fmt::print("\n");
    matrix.push_back(row);
  }
  const nlohmann::json j = {
      {"env", es.name}, {"victims", names}, {"policies", victim_args}, {"attacks", attack_paths}, {"matrix", matrix}};
  if (!f.out.empty()) WriteFileAtomic(f.out, j.dump(2) + "\n");
  return 0;
}

RegisterCommand reg("transfer", "Transferability of BO adversarial states between victims of one env",
                    [](CLI::App& app) -> std::function<int()> {
                      auto f = std::make_shared<TransferFlags>();
                      AddEnvFlags(app, f->env);
                      app.add_option("--victims", f->victims, "Victim policies, comma-separated")->required();
                      app.add_option("--attacks", f->attacks,
                                     "Their BO attack sets (attack_bo.h5), comma-separated, same order")
                          ->required();
                      app.add_option("--names", f->names,
                                     "Display names, comma-separated (default: the policy arguments)");
                      app.add_option("--threads", f->threads, "Worker threads (0 = all cores)")->capture_default_str();
                      app.add_option("--out", f->out, "Write transfer.json here (docs/run-directory.md)");
                      return [f] { return RunTransfer(*f); };
                    });

}  // namespace
}  // namespace advshield::cli
