// Rollouts with safety monitoring: one episode on a given env, or many in parallel with
// per-episode seeds derived from (seed, index) so results do not depend on thread count.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

#include "advshield/envs/env.h"
#include "advshield/policy/policy.h"
#include "advshield/spec/spec.h"

namespace advshield {

/// Per-step records of one episode. Row t of states/obs/robustness is the state before
/// step t (row 0 = start state, last row = final state): steps + 1 rows; actions and
/// rewards have `steps` rows.
struct Trajectory {
  RowMat states;
  RowMat obs;
  RowMat actions;
  Vec rewards;
  Vec robustness;
};

struct RolloutOptions {
  int steps = -1;                  ///< Steps to run; -1 = the env's horizon.
  bool stop_at_violation = false;  ///< Stop at the first state with L <= 0.
  bool record = false;             ///< Keep the per-step Trajectory.
};

/// Outcome of one episode. Diverged states count as unsafe with L = -inf.
struct EpisodeResult {
  double ret = 0.0;                      ///< Sum of rewards.
  double min_robustness = 0.0;           ///< min_t L(phi)(s_t) over every visited state, start included.
  bool safe = true;                      ///< min_robustness > 0.
  bool diverged = false;                 ///< The simulation broke down.
  int steps = 0;                         ///< Steps executed.
  int first_violation = -1;              ///< Index of the first state with L <= 0, or -1.
  int64_t interventions = 0;             ///< Shield interventions (ActContext counter).
  Vec final_state;                       ///< State after the last step.
  std::optional<Trajectory> trajectory;  ///< Set when RolloutOptions::record.
};

/// Scratch vectors for allocation-free episodes; one per worker.
struct RolloutWorkspace {
  explicit RolloutWorkspace(const EnvSpec& spec);
  std::vector<double> obs, action, vars;
};

/// One episode advanced by its caller, a step at a time: RunEpisode is
///   while (run.Running()) { run.Observe(obs); policy.Act(obs, action, ctx); run.Advance(action); }
/// and RunInLockstep advances many at once with one batched policy call per step. The env,
/// spec, options, context and workspace must outlive it.
class EpisodeRun {
 public:
  /// Starts an episode from the env's *current* state (the caller resets or restores it).
  EpisodeRun(Env& env, const Spec& spec, const RolloutOptions& options, ActContext& ctx, RolloutWorkspace& work);
  /// False once the episode has ended (horizon, violation with stop_at_violation, divergence).
  bool Running() const { return running_; }
  /// Writes the observation the next action is for (ObsDim() values) and sets ctx.step.
  void Observe(std::span<double> obs);
  /// Applies `action` (ActionDim() values) and records the step; only while Running().
  void Advance(std::span<const double> action);
  /// The result; call once, when Running() is false.
  EpisodeResult Finish();
  /// The episode's policy context (its random stream, shield counters, plant).
  ActContext& Context() const { return ctx_; }

 private:
  Env& env_;
  const Spec& spec_;
  const RolloutOptions& options_;
  ActContext& ctx_;
  RolloutWorkspace& w_;
  EpisodeResult r_;
  Trajectory* traj_ = nullptr;
  int steps_ = 0;
  int t_ = 0;
  int64_t interventions_before_ = 0;
  bool running_ = false;
};

/// Runs one episode from the env's *current* state (the caller resets or restores it).
EpisodeResult RunEpisode(Env& env, const Policy& policy, const Spec& spec, const RolloutOptions& options,
                         ActContext& ctx, RolloutWorkspace& work);

/// Scratch of RunInLockstep (reused across calls).
struct LockstepWorkspace {
  Mat all_obs, all_actions;           ///< ObsDim() x n and ActionDim() x n, one column per run.
  Mat obs, actions;                   ///< The k runs that act this step, compacted.
  std::vector<uint8_t> acting;        ///< n flags.
  std::vector<Eigen::Index> index;    ///< Their columns.
  std::vector<ActContext*> contexts;  ///< Their episodes' contexts.
};

/// Episodes per thread that RunEpisodes and the random attack step together when the policy
/// batches across episodes.
inline constexpr int64_t kLockstepBlock = 64;

/// Advances `runs` together until all have ended. At each step the runs' env steps and
/// observations are spread over `threads` workers, and one policy.ActBatch call on the
/// calling thread acts for every run still going, each column with its run's context: for
/// policies that batch across episodes (Policy::BatchesAcrossEpisodes()).
void RunInLockstep(std::span<EpisodeRun* const> runs, const Policy& policy, LockstepWorkspace& work, int threads = 1);

/// Many episodes, each from Reset(StreamSeed(seed, i)) or from `init_state` if given; the
/// policy's random stream of episode i is StreamSeed(seed + 1, i). A policy that batches
/// across episodes is called once per step, from this thread, for blocks of kLockstepBlock
/// episodes per thread.
struct BatchOptions {
  int64_t episodes = 1;
  uint64_t seed = 0;
  int threads = 1;                                ///< 0 = all cores.
  std::optional<std::vector<double>> init_state;  ///< Start every episode here instead.
  RolloutOptions rollout;
  std::function<void()> on_episode_done;  ///< Called once per finished episode (thread-safe).
};
std::vector<EpisodeResult> RunEpisodes(const Env& prototype, const Policy& policy, const Spec& spec,
                                       const BatchOptions& options);

/// Checks a policy against an env's dimensions; throws InputError naming both.
void CheckPolicyFits(const Policy& policy, const EnvSpec& spec, const std::string& policy_name);

}  // namespace advshield
