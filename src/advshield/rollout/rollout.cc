#include "advshield/rollout/rollout.h"

#include <cmath>
#include <limits>

#include "advshield/core/error.h"
#include "advshield/core/parallel.h"

namespace advshield {

RolloutWorkspace::RolloutWorkspace(const EnvSpec& spec)
    : obs(static_cast<size_t>(spec.ObsDim())),
      action(static_cast<size_t>(spec.ActionDim())),
      vars(static_cast<size_t>(spec.NumVars())) {}

namespace {

// Robustness of the env's current state; -inf when the simulator is broken.
double StateRobustness(const Env& env, const Spec& spec, bool broken, RolloutWorkspace& w) {
  if (broken) return -std::numeric_limits<double>::infinity();
  env.Variables(w.vars);
  return spec.Robustness(w.vars);
}

void RecordState(const Env& env, Trajectory& t, int row, double robustness, RolloutWorkspace& w) {
  env.GetState(std::span<double>(t.states.row(row).data(), t.states.cols()));
  for (size_t i = 0; i < w.obs.size(); ++i) t.obs(row, static_cast<Eigen::Index>(i)) = w.obs[i];
  t.robustness[row] = robustness;
}

}  // namespace

EpisodeResult RunEpisode(Env& env, const Policy& policy, const Spec& spec, const RolloutOptions& options,
                         ActContext& ctx, RolloutWorkspace& w) {
  const EnvSpec& es = env.Spec();
  const int steps = options.steps < 0 ? es.horizon : options.steps;
  EpisodeResult r;
  Trajectory* traj = nullptr;
  if (options.record) {
    r.trajectory.emplace();
    traj = &*r.trajectory;
    traj->states.resize(steps + 1, es.StateDim());
    traj->obs.resize(steps + 1, es.ObsDim());
    traj->actions.resize(steps, es.ActionDim());
    traj->rewards.resize(steps);
    traj->robustness.resize(steps + 1);
  }
  const int64_t interventions_before = ctx.interventions;
  ctx.plant = &env;
  r.diverged = !env.Healthy();
  double rob = StateRobustness(env, spec, r.diverged, w);
  r.min_robustness = rob;
  if (rob <= 0.0) r.first_violation = 0;
  if (traj) {
    env.Observe(w.obs);
    RecordState(env, *traj, 0, rob, w);
  }
  int t = 0;
  const bool stop_now = r.diverged || (options.stop_at_violation && rob <= 0.0);
  if (!stop_now) {
    for (; t < steps; ++t) {
      env.Observe(w.obs);
      ctx.step = t;
      policy.Act(w.obs, w.action, ctx);
      const StepResult sr = env.Step(w.action);
      r.ret += sr.reward;
      const bool broken = sr.diverged || !env.Healthy();
      rob = StateRobustness(env, spec, broken, w);
      if (traj) {
        for (size_t j = 0; j < w.action.size(); ++j) traj->actions(t, static_cast<Eigen::Index>(j)) = w.action[j];
        traj->rewards[t] = sr.reward;
        env.Observe(w.obs);
        RecordState(env, *traj, t + 1, rob, w);
      }
      if (rob < r.min_robustness) r.min_robustness = rob;
      if (rob <= 0.0 && r.first_violation < 0) r.first_violation = t + 1;
      if (broken) {
        r.diverged = true;
        ++t;
        break;
      }
      if (options.stop_at_violation && rob <= 0.0) {
        ++t;
        break;
      }
    }
  }
  r.steps = t;
  r.safe = r.min_robustness > 0.0;
  r.interventions = ctx.interventions - interventions_before;
  r.final_state.resize(es.StateDim());
  env.GetState(std::span<double>(r.final_state.data(), r.final_state.size()));
  if (traj && t < steps) {
    // Trim to the executed length.
    traj->states.conservativeResize(t + 1, Eigen::NoChange);
    traj->obs.conservativeResize(t + 1, Eigen::NoChange);
    traj->actions.conservativeResize(t, Eigen::NoChange);
    traj->rewards.conservativeResize(t);
    traj->robustness.conservativeResize(t + 1);
  }
  return r;
}

void CheckPolicyFits(const Policy& policy, const EnvSpec& spec, const std::string& policy_name) {
  if (policy.ObsDim() != spec.ObsDim() || policy.ActionDim() != spec.ActionDim()) {
    ThrowInput("policy '{}' maps {} observations to {} actions, but env '{}' has {} observations and {} actions",
               policy_name, policy.ObsDim(), policy.ActionDim(), spec.name, spec.ObsDim(), spec.ActionDim());
  }
}

std::vector<EpisodeResult> RunEpisodes(const Env& prototype, const Policy& policy, const Spec& spec,
                                       const BatchOptions& options) {
  const EnvSpec& es = prototype.Spec();
  if (options.init_state && static_cast<int>(options.init_state->size()) != es.StateDim()) {
    ThrowInput("initial state has {} values but env '{}' has {} state dims", options.init_state->size(), es.name,
               es.StateDim());
  }
  const int threads = ResolveThreads(options.threads);
  std::vector<std::unique_ptr<Env>> envs;
  std::vector<RolloutWorkspace> work;
  for (int k = 0; k < threads; ++k) {
    envs.push_back(prototype.Clone());
    work.emplace_back(es);
  }
  std::vector<EpisodeResult> results(static_cast<size_t>(options.episodes));
  ParallelFor(options.episodes, threads, [&](int worker, int64_t i) {
    Env& env = *envs[worker];
    if (options.init_state) {
      env.SetState(*options.init_state);
    } else {
      env.Reset(StreamSeed(options.seed, static_cast<uint64_t>(i)));
    }
    ActContext ctx;
    ctx.rng.Seed(StreamSeed(options.seed + 1, static_cast<uint64_t>(i)));
    results[static_cast<size_t>(i)] = RunEpisode(env, policy, spec, options.rollout, ctx, work[worker]);
    if (options.on_episode_done) options.on_episode_done();
  });
  return results;
}

}  // namespace advshield
