// Cross-entropy search over piecewise-constant offsets to a base controller's actions, from an
// exact simulator snapshot (docs/ceiling.md "Sampling", docs/fallbacks.md "Sampling MPC").
// The ceiling runs it over an attack's window to find a safe sequence (a certificate); the
// sampling MPC runs it over its horizon at every control step and applies the best first action.
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include "advshield/core/schema.h"
#include "advshield/core/types.h"
#include "advshield/envs/env.h"
#include "advshield/policy/policy.h"
#include "advshield/rollout/rollout.h"
#include "advshield/spec/spec.h"

namespace advshield {

/// The largest SamplingOptions::offset_weight: the price is at most 4 x weight, and a safe
/// candidate must outscore an unsafe one by more than the 0.49 robustness term allows.
inline constexpr double kMaxOffsetWeight = 0.1;

/// A candidate adds a piecewise constant offset (`knots` segments over the first `plan_steps`
/// steps) to a base controller's closed-loop action; the base controller flies the rest of
/// the window unchanged. Bases are tried in order.
struct SamplingOptions {
  int samples = 32;       ///< Candidates per iteration (the first is the current mean).
  int iterations = 5;     ///< Cross-entropy iterations per base controller.
  int elites = 6;         ///< Best candidates that refit the mean and std.
  int knots = 4;          ///< Offset segments over the planned steps.
  int plan_steps = 60;    ///< Steps of the window the offsets cover (capped at the window).
  double init_std = 0.5;  ///< Initial offset std in units of each action's half-range.
  /// Price of the candidate's mean squared offset (in half-ranges) in its score, at most
  /// kMaxOffsetWeight so that a safe candidate always outscores an unsafe one; > 0 makes the search look for the
  /// smallest safe correction and stop early only when the base itself holds. Set by the MPC
  /// (MpcOptions::offset_weight); not a ceiling setting, so not in the schema below.
  double offset_weight = 0.0;
};

/// The schema of SamplingOptions (core/schema.h): config keys, CLI flags, rules.
template <class V>
void VisitFields(V& v, SamplingOptions& o) {
  v("samples", o.samples, "candidates per iteration (the first is the current mean)", schema::AtLeast(1));
  v("iterations", o.iterations, "cross-entropy iterations per base controller", schema::AtLeast(1));
  v("elites", o.elites, "best candidates that refit the mean and std", schema::AtLeast(1));
  v("knots", o.knots, "piecewise-constant offset segments over the planned steps", schema::AtLeast(1));
  v("plan_steps", o.plan_steps, "steps of the window the offsets cover", schema::AtLeast(1));
  v("init_std", o.init_std, "first offset std, in action half-ranges", schema::Above(0));
}

/// Throws InputError naming `what` (e.g. "ceiling sampling") and the first setting that
/// breaks its rule.
void CheckSamplingOptions(const SamplingOptions& options, const char* what);

/// One worker's search (owns an env clone and scratch; not thread-safe, one per thread).
class OffsetSearch {
 public:
  /// `bases` must outlive the search.
  OffsetSearch(const Env& env, const Spec& spec, std::vector<const Policy*> bases, const SamplingOptions& options);

  struct Outcome {
    bool stopped = false;  ///< A candidate's robustness exceeded `stop_above`.
    /// Max rollout robustness over all candidates, or the stopping candidate's.
    double robustness = -std::numeric_limits<double>::infinity();
    double best_score = -std::numeric_limits<double>::infinity();  ///< Score of `actions`.
    RowMat actions;     ///< Actions (window x ActionDim) of the best-scored (or stopping) candidate.
    Vec offsets;        ///< That candidate's offsets (knots x ActionDim, knot-major).
    int base = 0;       ///< Index into the bases of that candidate's base controller.
    int64_t steps = 0;  ///< Env steps simulated.
  };

  /// Searches from `start` over `window` steps; `seed` drives the offsets, `policy_seed` the
  /// base controllers' streams. A candidate scores the steps it stays safe (window + 1 if it
  /// never violates the spec) plus 0.49 x its min robustness capped at `robustness_cap` and
  /// clamped to [-1, 1], minus offset_weight x its mean squared offset; ties go to the earlier
  /// candidate (the first is the base itself). The search stops at the first candidate whose
  /// robustness exceeds `stop_above` (with offset_weight > 0: only if it is the base itself).
  /// `warm` (optional, the `offsets` of an earlier Outcome of the same sizes) warm-starts the
  /// first base controller: its first iteration tries the base itself, then `warm`, then
  /// samples around `warm` (docs/fallbacks.md "Warm start").
  /// The result lives in the search and is overwritten by the next Run (no allocation once
  /// the sizes are set). A base that batches across episodes (a batched Python callable)
  /// gets one ActBatch per step for each group of 8 candidates of an iteration, each on its
  /// own env clone; the outcome is the same as one candidate at a time, `steps` included (it counts
  /// the candidates up to the stopping one, though later ones ran alongside until it ended).
  const Outcome& Run(const SimState& start, int window, uint64_t seed, uint64_t policy_seed, double stop_above,
                     double robustness_cap = std::numeric_limits<double>::infinity(), const Vec* warm = nullptr);

  /// Flies base `base` plus `offsets` (knots x ActionDim, as Outcome::offsets) from `start`
  /// over `window` steps, as one candidate of Run (offsets over the first min(plan_steps,
  /// window) steps); returns its score without the offset price and sets `robustness` to its
  /// min robustness.
  double Fly(const SimState& start, int window, const Vec& offsets, uint64_t policy_seed, double& robustness,
             size_t base = 0);

  /// Writes to `next` the state that `start` (the last Run's) reaches under the last
  /// Outcome's first action: where the plant will be when it applies `actions` row 0.
  void StepFirstAction(const SimState& start, SimState& next);

 private:
  // One candidate's rollout, advanced a step at a time so that the candidates of an
  // iteration can be stepped together when the base controller batches across episodes.
  struct Candidate {
    Env* env = nullptr;
    ActContext ctx;
    double robustness = 0.0;  // min robustness so far
    int survived = 0;         // steps it stayed safe (window + 1 if it never violates)
    int t = 0;                // next step
    int64_t steps = 0;        // env steps simulated
    bool running = false;
  };
  void Begin(Candidate& k, const SimState& start, int window, uint64_t policy_seed);
  // Adds candidate c's offsets to the base's `action` (its step's), records, steps the env.
  void Advance(int c, std::span<double> action, int window, int plan, int knots);
  // Its score: the steps it stayed safe plus 0.49 x its min robustness capped at `cap`.
  double Score(const Candidate& k, double cap) const;
  // Candidate c alone, on env_ (the path of a base that does not batch).
  void RolloutOne(int c, const SimState& start, int window, const Policy& base, int plan, int knots,
                  uint64_t policy_seed);
  // True when ended candidate c stops the search (Run's rule).
  bool Stops(int c, double stop_above) const;
  // Candidates first..first+count-1 together, each on its own env clone, one ActBatch per
  // step; the candidates after the first one that stops the search are cut once it has ended.
  void RolloutTogether(int first, int count, const SimState& start, int window, const Policy& base, int plan, int knots,
                       uint64_t policy_seed, double stop_above);

  std::unique_ptr<Env> env_;
  std::vector<std::unique_ptr<Env>> clones_;  // one per candidate, made when a base batches
  const Spec& spec_;
  std::vector<const Policy*> bases_;
  SamplingOptions opt_;
  RolloutWorkspace work_;
  Vec low_, high_, half_;
  std::vector<Vec> thetas_;
  std::vector<Candidate> candidates_;
  std::vector<RowMat> records_;  // each candidate's applied actions (window x ActionDim)
  Mat batch_obs_, batch_actions_;
  std::vector<ActContext*> batch_contexts_;
  std::vector<int> batch_index_;
  Vec mean_, sd_, var_;
  std::vector<double> scores_;
  std::vector<int> order_;
  Outcome out_;
};

}  // namespace advshield
