// The paper's defense metrics (docs/pipeline.md "Evaluation"): defense success, attack
// improvement, performance of original vs shielded, the C sweep, transferability. Every
// rate carries its count and 95% Clopper-Pearson interval (core/stats.h).
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "advshield/attack/attack.h"
#include "advshield/core/schema.h"
#include "advshield/core/stats.h"
#include "advshield/eval/eval_journal.h"
#include "advshield/shield/shield_policy.h"

namespace advshield {

/// Outcome of replaying the unsafe evaluations of an attack set under another policy.
struct ReplayResult {
  Rate safe;                  ///< Replays that stayed safe / unsafe evaluations replayed.
  Rate unsafe;                ///< The complement (transferability uses it).
  int64_t interventions = 0;  ///< Shield interventions over all replays.
  int64_t steps = 0;          ///< Env steps over all replays.
  int64_t diverged = 0;       ///< Replays that diverged (simulator breakdown or a non-finite action; counted unsafe).
  std::vector<int64_t> eval_index;          ///< The replayed evaluations of the set, increasing.
  std::vector<uint8_t> stayed_safe;         ///< Per replayed evaluation: 1 if the policy kept it safe.
  std::vector<int64_t> interventions_each;  ///< Per replayed evaluation: shield interventions.
  std::vector<int64_t>
      steps_each;  ///< Per replayed evaluation: env steps (up to the violation when the set stops there).
};

/// Replays every unsafe evaluation of `set` (k, delta; the set's horizon and stop rule; the
/// policy stream AttackEvalRngSeed(set seed, i)) under `policy` from `nominal`, which must be
/// the trajectory the set was made from, with snapshots (ReplayNominal). Parallel, thread-count
/// independent. Defense success = ReplayUnsafe(shield).safe; transferability = .unsafe.
/// `only` (increasing indices of unsafe evaluations) replays just those; empty = every one.
/// `on_progress` (optional) is called with 1 after each replay, from the worker threads.
/// `journal` (optional) supplies the replays it already holds (by evaluation index) and
/// records each new one as it finishes.
ReplayResult ReplayUnsafe(const Env& env, const Policy& policy, const Spec& spec, const NominalTrajectory& nominal,
                          const AttackSet& set, int threads, std::span<const int64_t> only = {},
                          const std::function<void(int64_t)>& on_progress = nullptr, const JournalPart& journal = {});

/// 1 - u_shielded / u_original (0 when u_original = 0: nothing to improve).
double AttackImprovement(int64_t u_original, int64_t u_shielded);

/// How much of a shield's evaluation runs: shared by `advshield evaluate` and the pipeline's
/// evaluate stage.
struct ShieldEvaluationOptions {
  int64_t episodes = 1000;          ///< Performance rollouts from the eps-box (victim and shield each).
  int c_sweep = 10;                 ///< C values swept over the detector's training margins (0 = none).
  int64_t c_sweep_episodes = 1000;  ///< Performance rollouts per C.
};

/// The schema of ShieldEvaluationOptions (core/schema.h).
template <class V>
void VisitFields(V& v, ShieldEvaluationOptions& o) {
  v("episodes", o.episodes, "performance rollouts from the eps-box", schema::AtLeast(1));
  v("c_sweep", o.c_sweep, "C values swept over the detector's training margins",
    schema::Rule{"be 0 (off) or >= 2", [](double x) { return x == 0 || x >= 2; }, {}});
  v("c_sweep_episodes", o.c_sweep_episodes, "performance rollouts per C", schema::AtLeast(1));
}

/// Returns and safety of rollouts from states drawn uniformly in the box around the nominal
/// trajectory (k uniform in [0, T), delta uniform), each run for the remaining T - k steps
/// without stopping at a violation.
struct PerformanceResult {
  int64_t episodes = 0;
  MeanStd ret;                  ///< Return mean and std over the episodes.
  Rate safe;                    ///< Episodes that stayed safe.
  Rate interventions;           ///< Shield steps / all steps.
  int64_t diverged = 0;         ///< Episodes that diverged (counted unsafe).
  std::vector<double> returns;  ///< Per episode (same order for every policy with the same seed).
};
/// Episode i uses the same start (k, delta) and policy stream for every policy given the same
/// seed (RandomStart), so original and shielded are compared on identical starts.
/// `on_progress` and `journal` as in ReplayUnsafe, per episode.
PerformanceResult EvaluatePerformance(const Env& env, const Policy& policy, const Spec& spec,
                                      const NominalTrajectory& nominal, const PerturbationBox& box, int64_t episodes,
                                      uint64_t seed, int threads,
                                      const std::function<void(int64_t)>& on_progress = nullptr,
                                      const JournalPart& journal = {});

/// (shielded - original) / |original|; 0 when original is 0.
double RelativeChange(double original, double shielded);

/// One point of the C sweep.
struct SweepPoint {
  double c = 0.0;
  ReplayResult defense;
  PerformanceResult performance;
};
/// `count` equally spaced C in [lo, hi] (count >= 2; lo <= hi).
std::vector<double> SweepValues(double lo, double hi, int count);
/// Defense success and performance of `shield` at every C. `journal` (optional) keeps point
/// i's replays and episodes in parts "sweepI-defense" and "sweepI-performance".
std::vector<SweepPoint> SweepThreshold(const Env& env, const ShieldPolicy& shield, const Spec& spec,
                                       const NominalTrajectory& nominal, const AttackSet& bo_set,
                                       const std::vector<double>& cs, int64_t episodes, uint64_t seed, int threads,
                                       std::span<const int64_t> only = {}, EvalJournal* journal = nullptr);

/// Everything `advshield evaluate` measures of a shield against a BO attack set.
struct ShieldEvaluation {
  ReplayResult defense;           ///< The shield replayed on every unsafe evaluation of the set.
  PerformanceResult original;     ///< The victim from the box (budget.episodes starts of `seed`).
  PerformanceResult shielded;     ///< The shield from the same starts.
  std::vector<SweepPoint> sweep;  ///< C swept over the detector's training margins (budget.c_sweep > 0).
};

/// Evaluates `shield` (its victim must be the set's) against the BO attack set `set` on its
/// own nominal trajectory (replayed from the set): defense, paired performance and the C
/// sweep. `detector_path` names the detector in the InputError given when a sweep is asked
/// for and the detector records no training margins. Shared by the CLI and the Python module.
ShieldEvaluation EvaluateShieldOnAttackSet(const Env& env, const Spec& spec, const ShieldPolicy& shield,
                                           const AttackSet& set, const std::string& detector_path,
                                           const ShieldEvaluationOptions& budget, uint64_t seed, int threads);

}  // namespace advshield
