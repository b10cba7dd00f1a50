// A fallback that chooses among stored correction plans (docs/fallbacks.md "Plan library"):
// the certificates of a sampling ceiling, each a few constant offsets to the victim's action,
// keyed by the observation they rescued. At a hand-over it looks up the plans of the nearest
// stored observations, checks them on a copy of the plant, and flies the first that holds.
#pragma once

#include <memory>
#include <span>
#include <string>
#include <vector>

#include "advshield/ceiling/ceiling.h"
#include "advshield/core/schema.h"
#include "advshield/core/types.h"
#include "advshield/envs/env.h"
#include "advshield/policy/policy.h"
#include "advshield/shield/detector.h"
#include "advshield/spec/spec.h"

namespace advshield {

/// Plans with the observations they rescued.
struct PlanLibrary {
  RowMat keys;             ///< n x ObsDim observations.
  std::vector<Vec> plans;  ///< n plans, knots x ActionDim offsets each (knot-major, action units).
  int knots = 4;           ///< Offset segments of a plan.
  int plan_steps = 60;     ///< Steps a plan's offsets cover.
};

/// The certified states of a sampling ceiling whose certificate came from the first base (the
/// victim). InputError naming `where` when the ceiling is not a sampling one, lacks plans or
/// observations (files from before session 16), or certifies no state.
PlanLibrary PlanLibraryOfCeiling(const CeilingResult& ceiling, const std::string& where);

/// The candidates of a hand-over: the victim alone (-1) and the `neighbours` stored plans whose
/// keys are nearest to `obs` (standardised by `scale`, 1 / std of each key dim; ties by
/// index), nearest first, leaving out stored state `exclude` (-1: none). `distance` is scratch.
void NearestCandidates(const PlanLibrary& lib, const Eigen::RowVectorXd& scale, std::span<const double> obs,
                       int neighbours, int exclude, std::vector<int>& candidates, std::vector<double>& distance);
/// 1 / std of each dim of the library's keys (what NearestCandidates standardises with).
Eigen::RowVectorXd KeyScale(const PlanLibrary& lib);

/// The plan scorer's input for (observation, candidate): the observation, the candidate's key
/// minus the observation, and the candidate's offsets (knots x ActionDim); the victim alone
/// (candidate -1) has key = observation and zero offsets. PlanFeatureDim values.
int PlanFeatureDim(const PlanLibrary& lib);
void PlanFeatures(const PlanLibrary& lib, std::span<const double> obs, int candidate, std::span<double> out);

/// States to learn choosing on: where each starts, and whether it is in the library.
struct RescueStates {
  RowMat obs;                      ///< n x ObsDim: the observation at the start.
  RowMat starts;                   ///< n x SimState size: the exact simulator state (SimState::data).
  std::vector<int> windows;        ///< n: steps the spec must hold from the start.
  std::vector<int> library_index;  ///< n: the state's own stored plan (left out of its candidates), or -1.
};
/// Every state a sampling ceiling tested, certified or not, in its order; library_index refers
/// to PlanLibraryOfCeiling(ceiling)'s plans. InputError naming `where` when the file has no
/// starts (written before session 17).
RescueStates RescueStatesOfCeiling(const CeilingResult& ceiling, const std::string& where);
/// Adds, for every certified state of `ceiling` (as RescueStatesOfCeiling read it into
/// `states`) and every t of `steps` with 0 < t < its window, the state its certificate reaches
/// after t steps (replayed open-loop on `env` from the exact start), with the rest of the
/// window and the same library_index. These are where a fallback re-chooses, after a plan
/// or after the shield handed back; after the plan's steps the victim alone holds there.
void AddFlightStates(const CeilingResult& ceiling, const Env& env, const std::vector<int>& steps, RescueStates& states);

/// The plan scorer's training data (docs/fallbacks.md "Plan scorer"): every state is flown
/// from its exact start for its window with each of its candidates (NearestCandidates, its own
/// plan left out), the victim acting with stream StreamSeed(seed, state). A row per flight,
/// PlanFeatures of the state's observation and the candidate, labelled kPlanHolds when the
/// spec held at every step (robustness > 0), else kPlanFails.
inline constexpr int kPlanFails = kSafeLabel;    ///< The scorer's class 0.
inline constexpr int kPlanHolds = kUnsafeLabel;  ///< Class 1: the candidate rescues the state.
struct PlanRescueData {
  DetectorDataset pairs;     ///< rows x PlanFeatureDim, env = the env's name.
  int64_t states = 0;        ///< States flown.
  int64_t rescued = 0;       ///< Of them, those some candidate rescues.
  int64_t victim_holds = 0;  ///< Of them, those the victim alone rescues.
  int64_t first_holds = 0;   ///< Of them, those the nearest stored plan rescues.
  int64_t env_steps = 0;     ///< Simulated.
  double wall_seconds = 0.0;
};
PlanRescueData PlanRescuePairs(const Env& env, const Spec& spec, const Policy& victim, const PlanLibrary& lib,
                               const RescueStates& states, int neighbours, uint64_t seed, int threads);

/// How the plan library chooses at a hand-over.
struct PlanLibraryOptions {
  int neighbours = 16;   ///< Stored plans tried, nearest first (standardised observations).
  int lookahead = 250;   ///< Steps each is simulated from the plant's state (0: none; needs a scorer).
  double margin = 0.05;  ///< A plan whose look-ahead robustness exceeds this is flown at once.
  /// Optional plan scorer (PlanRescuePairs' classifier over PlanFeatures): candidates are tried
  /// in the order of its margin (most likely to hold first) instead of nearest first; without
  /// look-ahead the first is flown unchecked, so a choice costs a forward pass per candidate.
  std::shared_ptr<const Detector> scorer;
  /// When no candidate holds the margin over the look-ahead: a cross-entropy search of
  /// `search_samples` plans per iteration for `search_iterations` iterations (offsets of the
  /// library's shape around the victim, the ceiling's search from the plant's state over the
  /// look-ahead), started as `search_start` says; its plan is flown when it holds or scores
  /// better than every candidate. 0: no search (the best candidate is flown).
  int search_samples = 0;
  int search_iterations = 2;  ///< Iterations of that search.
  /// Where that search starts: "best" (warm-started from the best candidate), "victim" (from
  /// zero offsets, as the ceiling's search starts), or "both" (from the best candidate, then,
  /// if that search does not hold, once more from the victim).
  std::string search_start = "best";
  /// Choose again at every step (a receding horizon: the first step of the plan chosen from
  /// here is flown, so the action depends on the state alone) instead of flying a chosen plan
  /// until its steps are used up.
  bool replan_every_step = false;
  /// Among the stored plans that hold the margin, fly the one with the smallest offsets (sum of
  /// squares) instead of the first in the order: nearby states then get similar corrections.
  /// The victim alone (no offsets) is still tried first and flown where it holds; every other
  /// candidate is then checked, not only up to the first that holds.
  bool pick_smallest = false;
};

/// How a library searches and when it chooses, as a schema (core/schema.h): config keys
/// aux.library_search_NAME, flags --library-search-NAME.
struct PlanSearchOptions {
  int samples = 0;                   ///< PlanLibraryOptions::search_samples.
  int iterations = 2;                ///< PlanLibraryOptions::search_iterations.
  std::string start = "best";        ///< PlanLibraryOptions::search_start.
  std::string replan = "hand-over";  ///< "every-step": PlanLibraryOptions::replan_every_step.
  std::string pick = "first";        ///< "smallest": PlanLibraryOptions::pick_smallest.
};
template <class V>
void VisitFields(V& v, PlanSearchOptions& o) {
  v("samples", o.samples,
    "plan library: plans per iteration of a search from the plant's state where no stored plan holds (0 = none)",
    schema::AtLeast(0));
  v("iterations", o.iterations, "plan library: iterations of that search", schema::AtLeast(1));
  v("start", o.start,
    "plan library: that search starts from the best candidate (best), from the victim alone as the ceiling's does "
    "(victim), or from the best then the victim (both)",
    schema::OneOf({"best", "victim", "both"}));
  v("replan", o.replan,
    "plan library: choose at a hand-over and fly the plan (hand-over), or choose again at every step and fly the "
    "first step of the choice (every-step: the action depends on the state alone, as a DAgger label should)",
    schema::OneOf({"hand-over", "every-step"}));
  v("pick", o.pick,
    "plan library: of the stored plans that hold, fly the first in the order (first) or the one with the smallest "
    "offsets (smallest: similar corrections at nearby states; every candidate is checked)",
    schema::OneOf({"first", "smallest"}));
}

/// The plan-library fallback correcting `victim` on `env` for `spec`. Each step it acts as
/// the victim plus the current plan's offset (clipped to the action bounds). It chooses a
/// plan when it has none, when the last call was not the episode's previous step, when the
/// plan's steps are used up, or at every step with `replan_every_step`: the victim alone
/// first, then the `neighbours` nearest stored plans, each simulated for `lookahead` steps on
/// its own copy of the plant; the first whose robustness stays above `margin` is flown (with
/// `pick_smallest`, the holding plan with the smallest offsets), else (after the search of
/// `search_samples`, if any) the best-scored one (steps survived, then robustness). It reads
/// the plant from ActContext::plant, as the sampling MPC does.
/// Thread-safe. InputError for bad options or a library of another size.
std::unique_ptr<Policy> MakePlanLibraryPolicy(const Env& env, const Spec& spec, std::shared_ptr<const Policy> victim,
                                              PlanLibrary library, const PlanLibraryOptions& options);

}  // namespace advshield
