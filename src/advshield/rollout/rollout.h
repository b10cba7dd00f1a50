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

/// Runs one episode from the env's *current* state (the caller resets or restores it).
EpisodeResult RunEpisode(Env& env, const Policy& policy, const Spec& spec, const RolloutOptions& options,
                         ActContext& ctx, RolloutWorkspace& work);

/// Many episodes, each from Reset(StreamSeed(seed, i)) or from `init_state` if given; the
/// policy's random stream of episode i is StreamSeed(seed + 1, i).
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
