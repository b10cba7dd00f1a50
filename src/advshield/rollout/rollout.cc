#include "advshield/rollout/rollout.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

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

EpisodeRun::EpisodeRun(Env& env, const Spec& spec, const RolloutOptions& options, ActContext& ctx,
                       RolloutWorkspace& work)
    : env_(env), spec_(spec), options_(options), ctx_(ctx), w_(work) {
  const EnvSpec& es = env.Spec();
  steps_ = options.steps < 0 ? es.horizon : options.steps;
  if (options.record) {
    r_.trajectory.emplace();
    traj_ = &*r_.trajectory;
    traj_->states.resize(steps_ + 1, es.StateDim());
    traj_->obs.resize(steps_ + 1, es.ObsDim());
    traj_->actions.resize(steps_, es.ActionDim());
    traj_->rewards.resize(steps_);
    traj_->robustness.resize(steps_ + 1);
  }
  interventions_before_ = ctx.interventions;
  ctx.plant = &env;
  r_.diverged = !env.Healthy();
  const double rob = StateRobustness(env, spec, r_.diverged, w_);
  r_.min_robustness = rob;
  if (rob <= 0.0) r_.first_violation = 0;
  if (traj_) {
    env.Observe(w_.obs);
    RecordState(env, *traj_, 0, rob, w_);
  }
  running_ = !(r_.diverged || (options.stop_at_violation && rob <= 0.0)) && steps_ > 0;
}

void EpisodeRun::Observe(std::span<double> obs) {
  env_.Observe(obs);
  ctx_.step = t_;
  ctx_.steps_left = steps_ - t_;
}

void EpisodeRun::Advance(std::span<const double> action) {
  ADVSHIELD_CHECK(running_);
  const StepResult sr = env_.Step(action);
  r_.ret += sr.reward;
  const bool broken = sr.diverged || !env_.Healthy();
  const double rob = StateRobustness(env_, spec_, broken, w_);
  if (traj_) {
    for (size_t j = 0; j < action.size(); ++j) traj_->actions(t_, static_cast<Eigen::Index>(j)) = action[j];
    traj_->rewards[t_] = sr.reward;
    env_.Observe(w_.obs);
    RecordState(env_, *traj_, t_ + 1, rob, w_);
  }
  if (rob < r_.min_robustness) r_.min_robustness = rob;
  if (rob <= 0.0 && r_.first_violation < 0) r_.first_violation = t_ + 1;
  ++t_;
  if (broken) {
    r_.diverged = true;
    running_ = false;
  } else if (options_.stop_at_violation && rob <= 0.0) {
    running_ = false;
  } else if (t_ >= steps_) {
    running_ = false;
  }
}

EpisodeResult EpisodeRun::Finish() {
  const EnvSpec& es = env_.Spec();
  r_.steps = t_;
  r_.safe = r_.min_robustness > 0.0;
  r_.interventions = ctx_.interventions - interventions_before_;
  r_.final_state.resize(es.StateDim());
  env_.GetState(std::span<double>(r_.final_state.data(), r_.final_state.size()));
  if (traj_ && t_ < steps_) {
    // Trim to the executed length.
    traj_->states.conservativeResize(t_ + 1, Eigen::NoChange);
    traj_->obs.conservativeResize(t_ + 1, Eigen::NoChange);
    traj_->actions.conservativeResize(t_, Eigen::NoChange);
    traj_->rewards.conservativeResize(t_);
    traj_->robustness.conservativeResize(t_ + 1);
  }
  return std::move(r_);
}

EpisodeResult RunEpisode(Env& env, const Policy& policy, const Spec& spec, const RolloutOptions& options,
                         ActContext& ctx, RolloutWorkspace& w) {
  EpisodeRun run(env, spec, options, ctx, w);
  while (run.Running()) {
    run.Observe(w.obs);
    policy.Act(w.obs, w.action, ctx);
    run.Advance(w.action);
  }
  return run.Finish();
}

void RunInLockstep(std::span<EpisodeRun* const> runs, const Policy& policy, LockstepWorkspace& w, int threads) {
  const auto n = static_cast<Eigen::Index>(runs.size());
  if (n == 0) return;
  const Eigen::Index od = policy.ObsDim(), ad = policy.ActionDim();
  w.all_obs.resize(od, n);
  w.all_actions.resize(ad, n);
  w.acting.assign(static_cast<size_t>(n), 0);  // per run: it acted at the last step
  for (;;) {
    // In parallel: apply each run's last action, then observe where it goes on.
    ParallelFor(n, threads, [&](int, int64_t r) {
      EpisodeRun& run = *runs[static_cast<size_t>(r)];
      if (w.acting[static_cast<size_t>(r)]) run.Advance({w.all_actions.col(r).data(), static_cast<size_t>(ad)});
      const bool going = run.Running();
      if (going) run.Observe({w.all_obs.col(r).data(), static_cast<size_t>(od)});
      w.acting[static_cast<size_t>(r)] = going ? 1 : 0;
    });
    // One policy call, on this thread, for every run that goes on.
    w.index.clear();
    for (Eigen::Index r = 0; r < n; ++r) {
      if (w.acting[static_cast<size_t>(r)]) w.index.push_back(r);
    }
    const auto k = static_cast<Eigen::Index>(w.index.size());
    if (k == 0) return;
    w.obs.resize(od, k);
    w.contexts.clear();
    for (Eigen::Index c = 0; c < k; ++c) {
      const Eigen::Index r = w.index[static_cast<size_t>(c)];
      w.obs.col(c) = w.all_obs.col(r);
      w.contexts.push_back(&runs[static_cast<size_t>(r)]->Context());
    }
    policy.ActBatch(w.obs, w.actions, w.contexts);
    ADVSHIELD_CHECK(w.actions.rows() == ad && w.actions.cols() == k);
    for (Eigen::Index c = 0; c < k; ++c) w.all_actions.col(w.index[static_cast<size_t>(c)]) = w.actions.col(c);
  }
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
  std::vector<EpisodeResult> results(static_cast<size_t>(options.episodes));
  const auto start = [&](Env& env, int64_t i, ActContext& ctx) {
    if (options.init_state) {
      env.SetState(*options.init_state);
    } else {
      env.Reset(StreamSeed(options.seed, static_cast<uint64_t>(i)));
    }
    ctx.rng.Seed(StreamSeed(options.seed + 1, static_cast<uint64_t>(i)));
  };
  if (!policy.BatchesAcrossEpisodes()) {
    std::vector<std::unique_ptr<Env>> envs;
    std::vector<RolloutWorkspace> work;
    for (int k = 0; k < threads; ++k) {
      envs.push_back(prototype.Clone());
      work.emplace_back(es);
    }
    ParallelFor(options.episodes, threads, [&](int worker, int64_t i) {
      Env& env = *envs[worker];
      ActContext ctx;
      start(env, i, ctx);
      results[static_cast<size_t>(i)] = RunEpisode(env, policy, spec, options.rollout, ctx, work[worker]);
      if (options.on_episode_done) options.on_episode_done();
    });
    return results;
  }
  // Lockstep: blocks of episodes stepped together, the envs in parallel and one policy call per
  // step on this thread (a Python callable is never called from two threads at once).
  const int64_t block = kLockstepBlock * threads;
  std::vector<std::unique_ptr<Env>> block_envs;
  std::vector<RolloutWorkspace> block_work;
  LockstepWorkspace lockstep;
  for (int64_t first = 0; first < options.episodes; first += block) {
    const int64_t count = std::min(block, options.episodes - first);
    while (static_cast<int64_t>(block_envs.size()) < count) {
      block_envs.push_back(prototype.Clone());
      block_work.emplace_back(es);
    }
    std::vector<ActContext> ctx(static_cast<size_t>(count));
    std::vector<std::optional<EpisodeRun>> runs(static_cast<size_t>(count));
    std::vector<EpisodeRun*> ptrs;
    for (int64_t j = 0; j < count; ++j) {
      Env& env = *block_envs[static_cast<size_t>(j)];
      start(env, first + j, ctx[static_cast<size_t>(j)]);
      runs[static_cast<size_t>(j)].emplace(env, spec, options.rollout, ctx[static_cast<size_t>(j)],
                                           block_work[static_cast<size_t>(j)]);
      ptrs.push_back(&*runs[static_cast<size_t>(j)]);
    }
    RunInLockstep(ptrs, policy, lockstep, threads);
    for (int64_t j = 0; j < count; ++j) {
      results[static_cast<size_t>(first + j)] = runs[static_cast<size_t>(j)]->Finish();
      if (options.on_episode_done) options.on_episode_done();
    }
  }
  return results;
}

}  // namespace advshield
