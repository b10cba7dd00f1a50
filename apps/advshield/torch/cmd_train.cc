// advshield train: trains an MLP policy with PPO, A2C, DDPG, TD3 or SAC, or clones a
// controller (bc) (docs/learning.md).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <memory>

#include "advshield/cli_util.h"
#include "advshield/command.h"
#include "advshield/core/error.h"
#include "advshield/learn/train.h"

namespace advshield::cli {
namespace {

struct TrainFlags {
  EnvFlags env;
  std::string algo = "ppo";
  int64_t steps = 100000;
  uint64_t seed = 0;
  std::string out;
  std::string config;
  std::string checkpoint;
  std::string curve;
  bool resume = false;
  std::string teacher;
  std::string init;
  bool quiet = false;
  int abort_after = 0;
};

int RunTrain(const TrainFlags& f) {
  const auto env = MakeEnvFromFlags(f.env);
  const learn::HyperParams hp = learn::LoadHyperParams(f.algo, f.config);
  if (f.out.size() < 8 || f.out.substr(f.out.size() - 7) != ".policy") {
    ThrowInput("--out '{}' must end in .policy (the file `advshield rollout --policy` reads)", f.out);
  }
  const std::string blas = learn::LoadedBlas();
  if (blas == "reference") {
    fmt::print(stderr,
               "advshield: warning: libtorch uses the reference BLAS; install libopenblas0-openmp for 2-20x faster "
               "training\n");
  }
  learn::TrainOptions opt;
  opt.algo = f.algo;
  opt.steps = f.steps;
  opt.seed = f.seed;
  opt.out = f.out;
  opt.checkpoint = f.checkpoint;
  opt.curve = f.curve;
  opt.resume = f.resume;
  if (f.abort_after > 0) {
    opt.after_checkpoint = [n = f.abort_after](int written) {
      if (written >= n) std::_Exit(3);  // a kill at a known point (resume tests)
    };
  }
  // Which algorithms take a teacher or an initial policy is Train's to check.
  std::unique_ptr<Policy> teacher;
  if (!f.teacher.empty()) {
    teacher = ResolvePolicy(f.teacher, *env);
    opt.teacher = teacher.get();
  }
  MlpPolicyData init;
  if (!f.init.empty()) {
    init = LoadMlpPolicy(f.init, *env)->Data();
    opt.init_policy = &init;
  }
  {
    std::ofstream cfg(f.out + ".hp.yaml");
    cfg << "# effective hyper-parameters of: advshield train --env " << env->Spec().name << " --algo " << f.algo
        << " --steps " << f.steps << " --seed " << f.seed << "\n"
        << learn::HyperParamsYaml(f.algo, hp);
  }
  learn::CurvePoint last;
  double last_wall = -1.0;
  if (!f.quiet) {
    opt.on_log = [&](const learn::CurvePoint& p) {
      const double dt = last_wall < 0.0 ? p.wall_seconds : p.wall_seconds - last_wall;
      const double sps = dt > 0.0 ? static_cast<double>(p.steps - last.steps) / dt : 0.0;
      const double gps = dt > 0.0 ? static_cast<double>(p.gradient_steps - last.gradient_steps) / dt : 0.0;
      fmt::print(
          "steps {:>9}  episodes {:>6}  mean return {:>12.6g}  env steps/s {:>8.0f}  grad steps/s {:>7.0f}  wall "
          "{:.1f} s\n",
          p.steps, p.episodes, p.mean_return, sps, gps, p.wall_seconds);
      std::fflush(stdout);
      last = p;
      last_wall = p.wall_seconds;
    };
  }
  const learn::TrainResult r = learn::Train(*env, hp, opt);
  if (f.algo == "bc") {
    fmt::print(
        "cloned {} on {}: {} steps of data in {} episodes, {} gradient steps, best validation MSE {:.3g} "
        "(normalised action units); {:.1f} s; wrote {}\n",
        teacher->Describe(), env->Spec().name, r.steps, r.episodes, r.gradient_steps, r.validation_mse, r.wall_seconds,
        f.out);
    return 0;
  }
  const double secs = std::max(r.wall_seconds, 1e-9);
  fmt::print(
      "trained {} on {}: {} steps, {} episodes, {} gradient steps; this run {:.1f} s, {:.0f} env steps/s, "
      "{:.0f} grad steps/s; wrote {}\n",
      f.algo, env->Spec().name, r.steps, r.episodes, r.gradient_steps, r.wall_seconds,
      static_cast<double>(r.steps - r.start_steps) / secs,
      static_cast<double>(r.gradient_steps - r.start_gradient_steps) / secs, f.out);
  return 0;
}

RegisterCommand reg(
    "train", "Train an MLP policy (ppo, a2c, trpo, ddpg, td3, sac, bc) and write a .policy file",
    [](CLI::App& app) -> std::function<int()> {
      auto f = std::make_shared<TrainFlags>();
      AddEnvFlags(app, f->env, /*with_spec=*/false);
      app.add_option("--algo", f->algo, "ppo | a2c | trpo | ddpg | td3 | sac | bc (behaviour cloning of --teacher)")
          ->capture_default_str();
      app.add_option("--steps", f->steps, "Total env steps (including resumed ones; bc: steps of teacher data)")
          ->capture_default_str();
      app.add_option("--teacher", f->teacher, "bc: the controller to clone (a builtin such as lqr, or a policy file)");
      app.add_option("--init", f->init, "ppo/a2c: start the actor from this .policy file (e.g. a bc clone)");
      app.add_option("--seed", f->seed, "Seed of network initialisation, resets and noise")->capture_default_str();
      app.add_option("--out", f->out,
                     "Output policy file (FILE.policy); also writes FILE.policy.ckpt, .curve.csv, .hp.yaml")
          ->required();
      app.add_option("--config", f->config, "YAML hyper-parameters (docs/learning.md); unknown keys are rejected");
      app.add_option("--checkpoint", f->checkpoint, "Checkpoint path (default: OUT.ckpt)");
      app.add_option("--curve", f->curve, "Learning-curve CSV (default: OUT.curve.csv)");
      app.add_flag("--resume", f->resume, "Continue from the checkpoint");
      app.add_flag("--quiet", f->quiet, "No progress lines");
      app.add_option("--abort-after-checkpoints", f->abort_after, "Testing: exit(3) right after this many checkpoints")
          ->group("");
      return [f] { return RunTrain(*f); };
    });

}  // namespace
}  // namespace advshield::cli
