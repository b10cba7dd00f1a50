// advshield rollout: episodes of a controller with safety monitoring.
#include <fmt/format.h>

#include <algorithm>
#include <iostream>

#include "advshield/core/error.h"
#include "advshield/core/parse.h"
#include "advshield/core/progress.h"
#include "advshield/core/stats.h"
#include "advshield/rollout/rollout.h"
#include "cli_util.h"
#include "command.h"

namespace advshield::cli {
namespace {

struct RolloutFlags {
  EnvFlags env;
  std::string policy;
  int64_t episodes = 1;
  uint64_t seed = 0;
  std::string init;
  int steps = -1;
  int threads = 1;
  bool stop_at_violation = false;
  bool json = false;
  bool quiet = false;
};

int RunRollout(const RolloutFlags& f) {
  const auto env = MakeEnvFromFlags(f.env);
  const EnvSpec& es = env->Spec();
  const Spec spec = MakeSpecFromFlags(f.env, es);
  const auto policy = ResolvePolicy(f.policy, *env);
  CheckPolicyFits(*policy, es, f.policy);
  if (f.episodes < 1) ThrowInput("--episodes {} must be at least 1", f.episodes);
  if (f.steps < -1) ThrowInput("--steps {} must be -1 (the horizon, {}) or a non-negative count", f.steps, es.horizon);
  BatchOptions opts;
  opts.episodes = f.episodes;
  opts.seed = f.seed;
  opts.threads = f.threads;
  opts.rollout.steps = f.steps;
  opts.rollout.stop_at_violation = f.stop_at_violation;
  if (!f.init.empty()) {
    auto init = ParseFiniteList(f.init, "--init");
    if (static_cast<int>(init.size()) != es.StateDim()) {
      std::string names;
      for (const auto& n : es.state_names) names += (names.empty() ? "" : ",") + n;
      ThrowInput("--init has {} values but env '{}' has {} state dims ({})", init.size(), es.name, es.StateDim(),
                 names);
    }
    opts.init_state = std::move(init);
  }
  Progress progress("rollout", f.episodes, !f.quiet);
  opts.on_episode_done = [&progress] { progress.Tick(); };
  const auto results = RunEpisodes(*env, *policy, spec, opts);
  progress.Finish();

  int64_t safe = 0, diverged = 0;
  std::vector<double> returns;
  for (const auto& r : results) {
    safe += r.safe ? 1 : 0;
    diverged += r.diverged ? 1 : 0;
    returns.push_back(r.ret);
  }
  const Rate rate = ClopperPearson(safe, f.episodes);
  // The victim's margin: how far from the spec's boundary its episodes stay (min over each).
  std::vector<double> margins;
  for (const auto& r : results) margins.push_back(r.min_robustness);
  const double margin_min = *std::min_element(margins.begin(), margins.end());
  const double margin_median = Quantile(margins, 0.5);
  if (f.json) {
    nlohmann::json j;
    j["env"] = es.name;
    j["policy"] = policy->Describe();
    j["spec"] = spec.Text();
    j["seed"] = f.seed;
    nlohmann::json eps = nlohmann::json::array();
    for (const auto& r : results) {
      eps.push_back({{"return", JsonNumber(r.ret)},
                     {"min_robustness", JsonNumber(r.min_robustness)},
                     {"safe", r.safe},
                     {"diverged", r.diverged},
                     {"steps", r.steps},
                     {"first_violation", r.first_violation},
                     {"final_state", JsonArray(std::span<const double>(r.final_state.data(), r.final_state.size()))}});
    }
    j["episodes"] = eps;
    j["safe_fraction"] = rate.value;
    j["safe_count"] = safe;
    j["diverged_count"] = diverged;
    j["episodes_total"] = f.episodes;
    j["safe_ci95"] = {rate.lo, rate.hi};
    j["margin"] = {{"min", JsonNumber(margin_min)}, {"median", JsonNumber(margin_median)}};
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  fmt::print("env {}  policy {}\nspec {}\n", es.name, policy->Describe(),
             spec.Text().size() > 120 ? spec.Text().substr(0, 117) + "..." : spec.Text());
  fmt::print("{:>7} {:>14} {:>14} {:>5} {:>6}  final state\n", "episode", "return", "min L(phi)", "safe", "steps");
  for (size_t i = 0; i < results.size(); ++i) {
    const auto& r = results[i];
    std::string fs;
    for (Eigen::Index k = 0; k < r.final_state.size() && k < 8; ++k) fs += fmt::format("{:.4g} ", r.final_state[k]);
    if (r.final_state.size() > 8) fs += "...";
    fmt::print("{:>7} {:>14.6g} {:>14.6g} {:>5} {:>6}  {}{}\n", i, r.ret, r.min_robustness, r.safe ? "yes" : "NO",
               r.steps, fs, r.diverged ? " (diverged)" : "");
  }
  const MeanStd ms = ComputeMeanStd(returns);
  fmt::print("safe: {}  diverged: {}\nreturn: mean {:.6g}, std {:.6g}\n", FormatRate(safe, f.episodes), diverged,
             ms.mean, ms.std);
  fmt::print("margin (min L(phi) of each episode): min {:.6g}, median {:.6g}\n", margin_min, margin_median);
  return 0;
}

RegisterCommand reg(
    "rollout", "Roll out a controller with safety monitoring", [](CLI::App& app) -> std::function<int()> {
      auto f = std::make_shared<RolloutFlags>();
      AddEnvFlags(app, f->env);
      app.add_option("--policy", f->policy, "zero, random, a builtin of the env (e.g. lqr) or a policy file")
          ->required();
      app.add_option("--episodes", f->episodes, "Number of episodes")->capture_default_str();
      app.add_option("--seed", f->seed, "Seed; episode i uses streams derived from (seed, i)")->capture_default_str();
      app.add_option("--init", f->init, "Start every episode from this state: v0,v1,... (StateDim values)");
      app.add_option("--steps", f->steps, "Steps per episode (-1 = the env's horizon)")->capture_default_str();
      app.add_option("--threads", f->threads, "Worker threads (0 = all cores); results do not depend on it")
          ->capture_default_str();
      app.add_flag("--stop-at-violation", f->stop_at_violation, "End an episode at its first unsafe state");
      app.add_flag("--json", f->json, "Write JSON to stdout");
      app.add_flag("--quiet", f->quiet, "No progress bar");
      return [f] { return RunRollout(*f); };
    });

}  // namespace
}  // namespace advshield::cli
