// The recoverability ceiling of an attack (docs/ceiling.md): for each unsafe state that an
// attack found, does *any* admissible action sequence keep the spec true over the same rollout
// window? Exact for linear envs with affine specs (linear programs, linear_recovery.h); for
// other envs a search for a safe sequence from the exact simulator state, whose successes
// are certificates (replayable bit for bit) and whose failures stay `unknown`, so the
// fraction is a lower bound. A shield's defense rate is read against this ceiling.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "advshield/attack/attack.h"
#include "advshield/ceiling/offset_search.h"
#include "advshield/core/stats.h"
#include "advshield/io/slot_journal.h"

namespace advshield {

/// What the ceiling says about one unsafe state.
enum class RecoveryLabel : uint8_t {
  kUnrecoverable = 0,  ///< Proven: no admissible action sequence keeps the spec (LP only).
  kRecoverable = 1,    ///< A certificate (safe action sequence) exists and is stored.
  kUnknown = 2,        ///< The search found no safe sequence (sampling only): not a proof.
};
const char* RecoveryLabelName(RecoveryLabel label);

struct CeilingOptions {
  std::string method = "auto";               ///< "auto" (lp where it applies, else sampling), "lp", "sampling".
  int64_t max_states = 0;                    ///< Test a seeded subsample of this many unsafe states (0 = all).
  int window = -1;                           ///< Steps from the perturbed state (-1 = the attack's own window).
  uint64_t seed = 0;                         ///< Subsample and sampling streams.
  int threads = 1;                           ///< 0 = all cores; results do not depend on it.
  SamplingOptions sampling;                  ///< The search of nonlinear envs (bases: the victim, then the fallback).
  std::function<void(int64_t)> on_progress;  ///< Called with the number of finished states, from the worker threads.
  /// Optional: each finished state is recorded here, and a state recorded by an earlier run of
  /// the same work (the journal's key) is taken from it instead of being computed again.
  SlotJournal* journal = nullptr;
};

/// Bump when a change to the ceiling's code makes it label or certify a state differently for
/// the same inputs: the pipeline stage's key and the CLI's journal key hold it, so a rerun
/// recomputes instead of reusing (v2: labels of the first build, with GLPK's presolve, were
/// wrong on a few states).
inline constexpr int kCeilingCodeVersion = 2;

/// The schema of the settings a run's config and the CLI share (core/schema.h): method,
/// max_states, window, then the sampling search's fields (one flat list). Seed, threads and
/// progress are the caller's.
template <class V>
void VisitFields(V& v, CeilingOptions& o) {
  v("method", o.method, "auto (lp where it applies, else sampling), lp (exact, linear envs), sampling",
    schema::OneOf({"auto", "lp", "sampling"}));
  v("max_states", o.max_states, "test a seeded sample of this many unsafe states (0 = all)", schema::AtLeast(0));
  v("window", o.window, "steps to keep safe from the perturbed state",
    schema::MinusOneOrPositive("the attack's window"));
  VisitFields(v, o.sampling);
}

/// One tested state.
struct CeilingState {
  int64_t eval_index = 0;  ///< Index into the attack set's evaluations.
  int k = 0;               ///< Attacked time index of the nominal trajectory.
  int window = 0;          ///< Steps checked from the perturbed state.
  RecoveryLabel label = RecoveryLabel::kUnknown;
  /// LP: optimal smallest slack of the strict predicates (-inf if infeasible); sampling: the
  /// best rollout robustness found.
  double margin = 0.0;
  /// Robustness of the stored certificate replayed on the env (NaN without certificate).
  double replay_robustness = 0.0;
  bool exact_checked = false;  ///< LP sign confirmed by the exact rational simplex.
  int64_t work = 0;            ///< LP solves (lp) or env steps simulated (sampling).
  /// Sampling: index into settings["bases"] of the certificate's base controller (-1: none).
  int plan_base = -1;
};

/// The ceiling of one attack set.
struct CeilingResult {
  std::string method;  ///< "lp" or "sampling" (the method actually used).
  std::string env, policy, spec;
  int64_t unsafe_total = 0;          ///< Unsafe evaluations in the attack set.
  int window_option = -1;            ///< The window asked for (-1 = the attack's).
  std::vector<CeilingState> states;  ///< In increasing eval_index.
  std::vector<RowMat> certificates;  ///< Per state: window x ActionDim actions, or empty.
  /// Sampling, per state: the certificate's plan, the offsets (knots x ActionDim, knot-major)
  /// that its base controller flew with (docs/ceiling.md), or empty.
  std::vector<Vec> plans;
  /// Per state (row): the perturbed observation the window starts from (tested x ObsDim).
  RowMat obs;
  /// Per state (row): the simulator snapshot the window starts from (SimState::data; empty in
  /// files from before session 17).
  RowMat starts;
  double wall_seconds = 0.0;   ///< Of the last invocation: states taken from a journal cost it nothing.
  int64_t resumed_states = 0;  ///< States taken from a journal (ComputeCeiling's options.journal).
  nlohmann::json settings = nlohmann::json::object();  ///< Method settings.

  int64_t Count(RecoveryLabel label) const;
  /// Recoverable / tested with its 95% interval (a lower bound when method is sampling).
  Rate Ceiling() const {
    return ClopperPearson(Count(RecoveryLabel::kRecoverable), static_cast<int64_t>(states.size()));
  }
  /// Certificates whose replay keeps the spec true.
  int64_t ReplayedSafe() const;
  /// Index into `states` of evaluation `eval_index`, or -1.
  int64_t Find(int64_t eval_index) const;
};

/// Computes the ceiling of the unsafe evaluations of `set` (made by `victim` on `env` from
/// `nominal`, replayed with snapshots). `fallback` (optional) is a second base controller for
/// the sampling search. Throws InputError for a method that does not apply, a window longer
/// than the horizon, or a set without unsafe states to test.
CeilingResult ComputeCeiling(const Env& env, const Policy& victim, const Spec& spec, const NominalTrajectory& nominal,
                             const AttackSet& set, const CeilingOptions& options, const Policy* fallback = nullptr);

/// The ceiling of an attack set read from `set_name`, made on `env` by `victim` under `spec`:
/// checks that the set belongs to this env and spec (InputError naming the file and the fix),
/// replays its nominal trajectory, and runs ComputeCeiling. The CLI's `ceiling` and the Python
/// module call it.
CeilingResult CeilingOfAttackSet(const Env& env, const Policy& victim, const Spec& spec, const AttackSet& set,
                                 const std::string& set_name, const CeilingOptions& options,
                                 const Policy* fallback = nullptr);

/// Robustness of the open-loop action sequence `actions` applied from the perturbed state of
/// evaluation `eval_index` of `set` (min over the start state and every later state).
double ReplayCertificate(const Env& env, const Spec& spec, const NominalTrajectory& nominal, const AttackSet& set,
                         int64_t eval_index, const RowMat& actions);

/// Writes `result` to an HDF5 file atomically (schema: docs/ceiling.md).
void SaveCeiling(const CeilingResult& result, const std::string& path);
/// Reads a file written by SaveCeiling; throws InputError naming the file on a bad one.
CeilingResult LoadCeiling(const std::string& path);

/// How a policy (the shield) did on the states a ceiling tested, from its replays of the
/// attack set's unsafe evaluations (`eval_index` increasing, `stayed_safe` and
/// `interventions` per replay, as ReplayUnsafe returns them).
struct DefenseAgainstCeiling {
  Rate recoverable_saved;  ///< Kept safe among the recoverable states: the defense of the recoverable.
  /// Kept safe although proven unrecoverable (must be 0: a check); empty when only the
  /// recoverable states were replayed.
  std::optional<int64_t> unrecoverable_saved = 0;
  std::optional<int64_t> unknown_saved = 0;  ///< Kept safe among states the search could not certify (same).
  /// A recoverable state the policy lost, and how: who was in control until the violation.
  struct Lost {
    int64_t eval_index = 0;
    int k = 0;
    double margin = 0.0;        ///< The ceiling's margin for it (LP slack or certificate robustness).
    int64_t interventions = 0;  ///< Steps the fallback flew in the replay (0: the detector never fired).
    int64_t steps = 0;          ///< Steps of the replay, up to the violation.
  };
  std::vector<Lost> lost;
};
/// InputError unless `ceiling` (read from `ceiling_path`) was computed on `set` (read from
/// `set_path`): the same env, and at each tested evaluation the same perturbed observation.
void CheckCeilingOfAttackSet(const CeilingResult& ceiling, const std::string& ceiling_path, const AttackSet& set,
                             const std::string& set_path);
/// Matches the replays (parallel arrays over increasing eval_index, as in ReplayResult) to the
/// ceiling's states. Every tested state must have a replay, or with `recoverable_only` every
/// recoverable one (the others are then not counted: unrecoverable_saved and unknown_saved
/// are empty).
DefenseAgainstCeiling DefendAgainstCeiling(const CeilingResult& ceiling, const std::vector<int64_t>& eval_index,
                                           const std::vector<uint8_t>& stayed_safe,
                                           const std::vector<int64_t>& interventions, const std::vector<int64_t>& steps,
                                           bool recoverable_only = false);
/// {"defense_of_recoverable": RateJson, "ceiling_lower_bound", "saved_unrecoverable",
///  "saved_unknown", "lost": {"count", "detector_silent", "fallback_failed", "fallback_flew_most",
///  "victim_flew_most", "states": [{"eval_index", "k", "margin", "interventions", "steps"}, ...]}}:
/// of the lost states, the detector never fired on `detector_silent`; on the others
/// (`fallback_failed`) the fallback flew at least half of the steps up to the violation
/// (`fallback_flew_most`: the fallback itself failed) or fewer (`victim_flew_most`: the
/// detector handed control back to the victim for most of them).
nlohmann::json DefenseAgainstCeilingJson(const CeilingResult& ceiling, const DefenseAgainstCeiling& d);

/// {"method", "window", "lower_bound", "unsafe_total", "tested", "recoverable",
///  "unrecoverable", "unknown", "ceiling": RateJson, "certificates_replayed_safe",
///  "exact_checked", "wall_seconds", "resumed_states", "settings"}.
nlohmann::json CeilingJson(const CeilingResult& result);

}  // namespace advshield
