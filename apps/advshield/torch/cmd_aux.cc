// advshield aux train: trains the auxiliary policy of a shield on M' (docs/pipeline.md
// "Auxiliary policy"; src/advshield/shield/aux_env.h) from a detector and a BO attack set.
#include <fmt/format.h>

#include "advshield/attack/attack.h"
#include "advshield/cli_schema.h"
#include "advshield/cli_util.h"
#include "advshield/command.h"
#include "advshield/core/error.h"
#include "advshield/learn/train.h"
#include "advshield/shield/aux_env.h"
#include "advshield/shield/detector.h"

namespace advshield::cli {
namespace {

struct AuxFlags {
  EnvFlags env;
  std::string victim, detector, attack, out, config;
  std::string algo = "ddpg";
  int64_t steps = 30000;
  uint64_t seed = 0;
  bool resume = false;
  bool quiet = false;
  AuxRewardOptions reward;
};

int RunAuxTrain(const AuxFlags& f) {
  const auto env = MakeEnvFromFlags(f.env);
  const EnvSpec& es = env->Spec();
  const auto spec = std::make_shared<const Spec>(MakeSpecFromFlags(f.env, es));
  std::shared_ptr<const Detector> detector = LoadDetector(f.detector, &es);
  const AttackSet set = LoadAttackSet(f.attack);
  if (set.env != es.name || set.perturbed_states.cols() != es.StateDim()) {
    ThrowInput("--attack '{}' was made on env '{}' (state dim {}), not '{}' (state dim {})", f.attack, set.env,
               set.perturbed_states.cols(), es.name, es.StateDim());
  }
  if (f.out.size() < 8 || !f.out.ends_with(".policy")) ThrowInput("--out '{}' must end in .policy", f.out);
  const auto starts = std::make_shared<const RowMat>(AuxStartStates(set));
  AuxRewardOptions reward = f.reward;
  ValidateAuxRewardOptions(reward, "flags", FlagSpelling(""));
  const auto aux_env = MakeAuxTrainingEnv(*env, detector, spec, starts, reward);
  const learn::HyperParams hp = learn::LoadHyperParams(f.algo, f.config);
  learn::TrainOptions t;
  t.algo = f.algo;
  t.steps = f.steps;
  t.seed = f.seed;
  t.out = f.out;
  t.resume = f.resume;
  if (!f.quiet) {
    t.on_log = [](const learn::CurvePoint& p) {
      fmt::print("steps {:>9}  episodes {:>6}  mean M' return {:>12.6g}  wall {:.1f} s\n", p.steps, p.episodes,
                 p.mean_return, p.wall_seconds);
      std::fflush(stdout);
    };
  }
  const learn::TrainResult r = learn::Train(*aux_env, hp, t);
  fmt::print(
      "trained aux policy ({}) on M' of {} from {} attack start states: {} steps, {} episodes, {:.1f} s; wrote {}\n",
      f.algo, es.name, starts->rows(), r.steps, r.episodes, r.wall_seconds, f.out);
  return 0;
}

RegisterCommand reg(
    "aux", "Auxiliary policy of the shield (subcommand: train)", [](CLI::App& app) -> std::function<int()> {
      auto f = std::make_shared<AuxFlags>();
      app.require_subcommand(1);
      CLI::App* train = app.add_subcommand("train", "Train the auxiliary policy on M' (detector + safety reward)");
      AddEnvFlags(*train, f->env);
      train->add_option("--policy", f->victim, "Victim policy (recorded for provenance; the attack set names it)");
      train->add_option("--detector", f->detector, "Detector file")->required();
      train->add_option("--attack", f->attack, "BO attack set whose unsafe rollouts give start states")->required();
      train->add_option("--algo", f->algo, "ppo | ddpg | a2c | td3 | sac")->capture_default_str();
      train->add_option("--steps", f->steps, "Env steps of training")->capture_default_str();
      train->add_option("--config", f->config, "YAML hyper-parameters (docs/learning.md)");
      train->add_option("--seed", f->seed, "Seed")->capture_default_str();
      train->add_option("--out", f->out, "Output .policy file")->required();
      AddSchemaFlags(*train, f->reward, "", "M' reward: ");
      train->add_option("--c", f->reward.threshold, "Detector threshold C")->capture_default_str();
      train->add_flag("--resume", f->resume, "Continue from OUT.ckpt");
      train->add_flag("--quiet", f->quiet, "No progress lines");
      return [f] { return RunAuxTrain(*f); };
    });

}  // namespace
}  // namespace advshield::cli
