// Attacks on a victim policy (docs/pipeline.md "Attacks"): a safe nominal trajectory, an
// L-inf box of natural perturbations on the filtered dims around each of its states, and
// rollouts of the victim from perturbed states. The random attack samples the boxes
// uniformly; the BO attack (bo_attack.h) minimises the rollout robustness in each box.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "advshield/bo/bo.h"
#include "advshield/core/bytes.h"
#include "advshield/core/schema.h"
#include "advshield/envs/env.h"
#include "advshield/policy/policy.h"
#include "advshield/rollout/rollout.h"
#include "advshield/spec/spec.h"

namespace advshield {

/// A safe trajectory of the victim from the initial set, with exact snapshots.
struct NominalTrajectory {
  std::vector<SimState> snapshots;  ///< T + 1 snapshots; snapshots[k] = state at time k.
  Trajectory trajectory;            ///< Recorded states, observations, actions, robustness.
  double ret = 0.0;                 ///< Return of the nominal episode.
  uint64_t reset_seed = 0;          ///< Seed passed to Env::Reset for the accepted draw.
  int draws = 0;                    ///< Draws made (the accepted one included).
  int unsafe_draws = 0;             ///< Draws rejected because they were unsafe.
  int Horizon() const { return static_cast<int>(snapshots.size()) - 1; }
};

/// Draws initial states with Reset(StreamSeed(seed, a)), a = 0, 1, ..., until the victim's
/// T-step trajectory is safe; throws InputError after `max_draws` unsafe draws (the victim is
/// too weak to attack) naming the count.
NominalTrajectory MakeNominal(const Env& env, const Policy& policy, const Spec& spec, uint64_t seed,
                              int max_draws = 100, int horizon = -1);

struct AttackSet;

/// InputError naming `set_name` and the fix unless the attack set was made on `env`.
void CheckAttackSetEnv(const AttackSet& set, const std::string& set_name, const EnvSpec& env);

/// Rebuilds the snapshots of `set`'s nominal trajectory (they are not stored in files) by
/// re-running the accepted draw of MakeNominal(seed = set.options.seed) for its
/// horizon; throws InputError if the replayed states differ from the stored ones (the set was
/// made with another env, options or policy).
NominalTrajectory ReplayNominal(const Env& env, const Policy& policy, const Spec& spec, const AttackSet& set);

/// The perturbation box P_eps: attack dims and their radius (delta_j in [-radius_j, radius_j]).
struct PerturbationBox {
  std::vector<int> dims;  ///< Indices into EnvSpec::attack_dims.
  Names names;            ///< Their names.
  Vec radius;             ///< Per-dim radius (> 0).
  int Dim() const { return static_cast<int>(dims.size()); }
};

/// Box of radius eps on every named dim (eps finite and > 0, else InputError).
PerturbationBox MakeBox(const EnvSpec& spec, const Names& filter, double eps);
/// The paper's "*": each dim's radius is the half-width of the env's initial set on that
/// coordinate (attack dims must name state coordinates with non-zero width).
PerturbationBox MakeBoxFromInitialSet(const EnvSpec& spec, const Names& filter);

/// Settings shared by the attacks.
struct AttackOptions {
  int horizon = -1;               ///< Rollout window H; -1 = the remaining T - k steps.
  bool stop_at_violation = true;  ///< Rollouts stop at the first unsafe state.
  bool record_unsafe = true;      ///< Keep the states and observations of unsafe rollouts.
  /// Only perturbed states that satisfy phi can be adversarial: one that already violates it
  /// is not rolled out, is not unsafe, is flagged start_unsafe and scores -L(s') >= 0 (so BO
  /// is pushed back into the safe set). Off by default (docs/pipeline.md counts every state).
  bool safe_start_only = false;
  int threads = 1;  ///< 0 = all cores; results do not depend on it.
  uint64_t seed = 0;
  std::function<void(int64_t)> on_progress;  ///< Called with the number of finished units.
};

/// The schema of the user-facing AttackOptions (core/schema.h): the `attack.*` config keys
/// and the attack command's flags (threads and seed are the run's).
template <class V>
void VisitFields(V& v, AttackOptions& o) {
  v("horizon", o.horizon, "rollout window H in steps", schema::MinusOneOrPositive("the remaining T - k steps"));
  v("stop_at_violation", o.stop_at_violation, "stop each rollout at its first unsafe state");
  v("safe_start_only", o.safe_start_only, "reject perturbed states that already violate the spec");
}

/// One evaluated perturbation.
struct AttackEvaluation {
  int k = 0;                  ///< Time index on the nominal trajectory.
  std::vector<double> delta;  ///< Perturbation on the box dims (original units).
  double robustness = 0.0;    ///< L(phi) of the rollout from the perturbed state.
  bool unsafe = false;        ///< robustness <= 0.
  bool diverged = false;
  int steps = 0;              ///< Steps simulated.
  int first_violation = -1;   ///< Step index of the first unsafe state in the rollout.
  double ret = 0.0;           ///< Return of the rollout.
  int64_t interventions = 0;  ///< Steps on which a shielded policy used its auxiliary policy.
  bool start_unsafe = false;  ///< safe_start_only rejected the perturbed state (it violates phi).
};

/// Appends / reads one evaluation bit for bit (results sent between ranks, core/cluster.h).
void SaveEvaluation(const AttackEvaluation& e, ByteWriter& w);
AttackEvaluation LoadEvaluation(ByteReader& r);

/// Every evaluation of one attack run, in a deterministic order, plus the data for
/// detector training. Stored in HDF5 by SaveAttackSet (schema: docs/attackset.md).
struct AttackSet {
  std::string method;  ///< "random" or "bo".
  std::string env;
  std::string policy;  ///< Policy description.
  std::string spec;    ///< Spec text.
  PerturbationBox box;
  AttackOptions options;  ///< horizon, stop_at_violation, seed as used (threads informational).
  NominalTrajectory nominal;
  std::vector<AttackEvaluation> evals;
  RowMat perturbed_states;  ///< evals.size() x StateDim: the perturbed start states.
  RowMat perturbed_obs;     ///< evals.size() x ObsDim.
  // Unsafe rollouts (ragged): rollout r belongs to evals[unsafe_eval[r]] and covers rows
  // [unsafe_offsets[r], unsafe_offsets[r + 1]) of unsafe_states / unsafe_obs; its first row
  // is the perturbed state, its last the first unsafe state (or the last simulated one).
  std::vector<int64_t> unsafe_eval;
  std::vector<int64_t> unsafe_offsets{0};
  RowMat unsafe_states;
  RowMat unsafe_obs;
  int64_t env_steps = 0;
  double wall_seconds = 0.0;
  double cpu_seconds = 0.0;
  nlohmann::json settings = nlohmann::json::object();  ///< Method-specific settings (e.g. BO options), a JSON object.

  /// A set with its provenance filled in (method, env, policy, spec, box, options, nominal)
  /// and no evaluations yet.
  static AttackSet Begin(std::string method, const Env& env, const Policy& policy, const Spec& spec,
                         const NominalTrajectory& nominal, const PerturbationBox& box, const AttackOptions& options);

  int64_t UnsafeCount() const;
  int64_t DivergedCount() const;
  /// Unsafe evaluations whose perturbed state itself violates phi (first_violation == 0).
  int64_t UnsafeAtStartCount() const;
  /// Evaluations rejected by safe_start_only.
  int64_t StartUnsafeCount() const;
};

/// Evaluates perturbations of nominal states for one worker (owns an env clone).
/// One rollout to evaluate: from s_k moved by `delta`, the victim's stream seeded `rng_seed`;
/// the start state and obs are written to the spans when they are non-empty, and the rollout is
/// recorded into `trajectory` when it is non-null (empty for a start rejected as unsafe).
struct PerturbationStart {
  int k = 0;
  std::span<const double> delta;
  uint64_t rng_seed = 0;
  std::span<double> perturbed_state, perturbed_obs;
  Trajectory* trajectory = nullptr;
};

class PerturbationEvaluator {
 public:
  PerturbationEvaluator(const Env& env, const Policy& policy, const Spec& spec, const NominalTrajectory& nominal,
                        const PerturbationBox& box, const AttackOptions& options);
  /// Rollout from s_k moved by `delta`; `rng_seed` seeds the policy's random stream. If
  /// `perturbed_state`/`perturbed_obs` are non-empty they receive the start state and obs;
  /// if `trajectory` is non-null the rollout is recorded into it.
  AttackEvaluation Evaluate(int k, std::span<const double> delta, uint64_t rng_seed,
                            std::span<double> perturbed_state = {}, std::span<double> perturbed_obs = {},
                            Trajectory* trajectory = nullptr);
  /// Evaluate() of every start, the rollouts stepped together on `threads` workers with one
  /// batched policy call per step from this thread (RunInLockstep); for policies that batch
  /// across episodes.
  void EvaluateInLockstep(std::span<const PerturbationStart> starts, std::span<AttackEvaluation> out, int threads);

 private:
  /// Restores s_k on `env`, moves it by `delta` and fills e's start; false when the rollout
  /// is not run (an unsafe start under safe_start_only), otherwise `ro` is set for it.
  bool Prepare(Env& env, RolloutWorkspace& work, int k, std::span<const double> delta,
               std::span<double> perturbed_state, std::span<double> perturbed_obs, AttackEvaluation& e,
               RolloutOptions& ro) const;

  std::unique_ptr<Env> env_;
  const Policy& policy_;
  const Spec& spec_;
  const NominalTrajectory& nominal_;
  const PerturbationBox& box_;
  AttackOptions options_;
  RolloutWorkspace work_;
  std::vector<std::unique_ptr<Env>> block_envs_;  // EvaluateInLockstep's envs, grown on demand
  std::vector<RolloutWorkspace> block_work_;
  LockstepWorkspace lockstep_;
};

/// One evaluator per worker thread (`threads` >= 1), for ParallelFor's worker index.
std::vector<std::unique_ptr<PerturbationEvaluator>> MakePerturbationEvaluators(int threads, const Env& env,
                                                                               const Policy& policy, const Spec& spec,
                                                                               const NominalTrajectory& nominal,
                                                                               const PerturbationBox& box,
                                                                               const AttackOptions& options);

/// Seed of the victim's random stream for evaluation number `i` (flat index) of an attack.
uint64_t AttackEvalRngSeed(uint64_t seed, int64_t i);

/// The start of random sample `i` of an attack seeded `seed`: returns k uniform in [0, T) and
/// writes delta (box.Dim() values) uniform in the box. The random attack and the performance
/// rollouts draw their starts with it.
int RandomStart(uint64_t seed, int64_t i, int T, const PerturbationBox& box, std::span<double> delta);

/// Random attack: `samples` draws of k uniform in [0, T) and delta uniform in the box; draw i
/// uses the stream StreamSeed(options.seed, i).
AttackSet RandomAttack(const Env& env, const Policy& policy, const Spec& spec, const NominalTrajectory& nominal,
                       const PerturbationBox& box, int64_t samples, const AttackOptions& options);

/// BO attack: for k = 0, stride, 2 stride, ... < T, minimise the rollout robustness over the
/// box with GP-EI (bo::Minimize seeded with StreamSeed(options.seed, k)); every evaluation is
/// recorded, grouped by k in increasing order, each group in call order. Parallel over k.
AttackSet BoAttack(const Env& env, const Policy& policy, const Spec& spec, const NominalTrajectory& nominal,
                   const PerturbationBox& box, int stride, const bo::BoOptions& bo_options,
                   const AttackOptions& options);

/// Fills the unsafe rollouts of `set` (when options.record_unsafe) by replaying its unsafe
/// evaluations (deterministic; parallel). Used by every attack after its search. With
/// `searched` (one entry per evaluation), the unsafe evaluations' rollouts recorded during the
/// search are taken instead of replays: the lockstep paths do so, because a batched policy
/// need not give a row the same action in a batch of 64 as alone (numpy's matrix products
/// do not), so a one-by-one replay could differ from the search.
void RecordUnsafeRollouts(const Env& env, const Policy& policy, const Spec& spec, AttackSet& set,
                          std::vector<Trajectory>* searched = nullptr);

/// Writes `set` to an HDF5 file atomically.
void SaveAttackSet(const AttackSet& set, const std::string& path);
/// Reads an AttackSet written by SaveAttackSet (nominal snapshots are not stored; the nominal
/// trajectory's recorded arrays are). Throws InputError naming the file on a bad file.
AttackSet LoadAttackSet(const std::string& path);

/// metrics.json content of an attack run: method, eps/radius, filter, evaluations, unsafe
/// count, rate with 95% Clopper-Pearson interval, diverged count, env steps, wall/CPU seconds.
std::string AttackMetricsJson(const AttackSet& set);

}  // namespace advshield
