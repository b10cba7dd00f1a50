// Model-predictive fallbacks (docs/fallbacks.md): controllers that plan from the current
// state with the env's own model and the safety spec as constraints, usable wherever a
// Policy is (the shield's auxiliary policy, attacks, evaluations).
#pragma once

#include <memory>

#include <nlohmann/json.hpp>

#include "advshield/ceiling/offset_search.h"
#include "advshield/core/schema.h"
#include "advshield/envs/env.h"
#include "advshield/fallback/plan_library.h"
#include "advshield/policy/policy.h"
#include "advshield/shield/detector.h"
#include "advshield/spec/spec.h"

namespace advshield {

/// Settings of the two model-predictive fallbacks (docs/fallbacks.md).
///
/// Linear envs: a receding-horizon LP. At every step it plans `horizon` actions that maximise
/// the smallest slack of the spec's predicates, capped at `margin`, plus every step's capped
/// slack, minus `action_weight` times the summed |u|, with the final state held at a safe
/// equilibrium when that is feasible, and applies the first one.
///
/// Other envs: sampling MPC. At every step it restores the plant's exact state into its own
/// copy of the simulator and runs the cross-entropy search of offset_search.h over `horizon`
/// steps (offsets over the first `plan_steps` of them, 0 = all) with the victim as the base
/// controller (`samples`, `iterations`, `elites`, `knots`,
/// `init_std`); the victim's own plan is tried first and kept when it stays `margin` inside
/// the spec, otherwise the best-scored plan's first action is applied. With `warm_start` the
/// offsets of the step's plan seed the next step's search when the plant is exactly where the
/// plan's first action led (docs/fallbacks.md "Warm start").
struct MpcOptions {
  int horizon = 20;             ///< Planned steps.
  double margin = 0.05;         ///< Robustness (spec units) beyond which safety is not pushed further.
  double action_weight = 1e-4;  ///< Linear: price of sum |u| in the objective (smooth, economical actions).
  int samples = 16;             ///< Sampling: candidate plans per iteration.
  int iterations = 3;           ///< Sampling: cross-entropy iterations.
  int elites = 4;               ///< Sampling: best plans that refit the distribution.
  int knots = 4;                ///< Sampling: piecewise-constant offset segments over the horizon.
  double init_std = 0.3;        ///< Sampling: initial offset std, in units of each action's half-range.
  bool warm_start = true;       ///< Sampling: start each step's search from the last step's plan.
  int plan_steps = 0;           ///< Sampling: steps the offsets cover (the victim flies the rest); 0 = horizon.
  /// Sampling: price of a plan's mean squared offset (half-ranges) in its score, in [0, 0.1]:
  /// > 0 applies the smallest safe correction found instead of the first (docs/fallbacks.md
  /// "Smallest correction"); 0 = the first plan that holds the margin.
  double offset_weight = 0.0;
};

/// The schema of MpcOptions (core/schema.h): config keys aux.mpc_NAME, flags --mpc-NAME.
template <class V>
void VisitFields(V& v, MpcOptions& o) {
  v("horizon", o.horizon, "mpc: planned steps", schema::AtLeast(1));
  v("margin", o.margin, "mpc: robustness beyond which safety is not pushed further", schema::Above(0));
  v("action_weight", o.action_weight, "linear mpc: price of sum |u|", schema::AtLeast(0));
  v("samples", o.samples, "sampling mpc: candidate plans per iteration", schema::AtLeast(1));
  v("iterations", o.iterations, "sampling mpc: cross-entropy iterations", schema::AtLeast(1));
  v("elites", o.elites, "sampling mpc: best plans that refit the distribution", schema::AtLeast(1));
  v("knots", o.knots, "sampling mpc: offset segments over the horizon", schema::AtLeast(1));
  v("init_std", o.init_std, "sampling mpc: first offset std, in action half-ranges", schema::Above(0));
  v("warm_start", o.warm_start, "sampling mpc: start each step's search from the last step's plan",
    schema::UnkeyedAt("false"));
  v("plan_steps", o.plan_steps, "sampling mpc: steps the offsets cover, the victim flying the rest (0 = horizon)",
    schema::AtLeast(0).UnkeyedAt("0"));
  v("offset_weight", o.offset_weight,
    "sampling mpc: price of a plan's mean squared offset; > 0 applies the smallest safe correction (0 = the first)",
    schema::Rule{fmt::format("be in [0, {}]", kMaxOffsetWeight),
                 [](double x) { return x >= 0 && x <= kMaxOffsetWeight; }}
        .UnkeyedAt("0"));
}

/// The linear MPC of `env` (a linear env) for `spec` (a conjunction of affine predicates).
/// Throws InputError naming the env or the spec when they do not qualify, or for bad options.
std::unique_ptr<Policy> MakeLinearMpcPolicy(const Env& env, const Spec& spec, const MpcOptions& options);

/// The sampling MPC of `env` (any env) for `spec`, correcting `base` (the victim). It reads the
/// plant's state from ActContext::plant, so it acts only inside loops that step an env (every
/// rollout, attack, evaluation and DAgger collection of the library). Thread-safe; its random
/// draws come from the episode's ActContext stream. Throws InputError for bad options.
std::unique_ptr<Policy> MakeSamplingMpcPolicy(const Env& env, const Spec& spec, std::shared_ptr<const Policy> base,
                                              const MpcOptions& options);

/// True when "mpc" means the linear MPC here: a linear env and a conjunction of affine
/// predicates; otherwise it means the sampling MPC.
bool UsesLinearMpc(const Env& env, const Spec& spec);

/// The settings that the MPC of that kind depends on: horizon, margin and action_weight
/// (linear) or horizon, margin, samples, iterations, elites, knots, init_std, warm_start,
/// plan_steps and offset_weight (sampling; the last three only away from the values that give
/// the behaviour from before they existed: off, 0 and 0).
nlohmann::json MpcSettingsJson(const MpcOptions& options, bool linear);

/// How a plan library chooses among its candidates beyond the MPC settings (plan_library.h).
struct PlanLibraryChoice {
  std::shared_ptr<const Detector> scorer;  ///< The classifier over PlanFeatures; null: nearest first.
  int scorer_lookahead = 0;  ///< With a scorer: steps each candidate is checked in score order (0: unchecked).
  PlanSearchOptions search;  ///< The search where no candidate holds, and when and what it picks.
};

/// Whether a fallback argument names a plan library (a sampling ceiling's `*.h5` file).
bool IsPlanLibraryArg(const std::string& arg);

/// A fallback argument: "mpc" (the linear MPC on a linear env with an affine spec, else the
/// sampling MPC around `victim`), a sampling ceiling's file `*.h5` (its plans as a library
/// around `victim`: `mpc.samples` plans tried, `mpc.horizon` steps of look-ahead, `mpc.margin`;
/// with `choice.scorer` the candidates are taken in the scorer's order and checked over
/// `choice.scorer_lookahead` steps instead; `choice.search` where none holds and for when it
/// chooses; plan_library.h), else anything ResolvePolicy takes. InputError for a scorer, a
/// search, re-planning at every step or picking the smallest plan with an argument that is not
/// a library.
std::unique_ptr<Policy> ResolveFallbackPolicy(const std::string& arg, const Env& env, const Spec& spec,
                                              const MpcOptions& mpc, std::shared_ptr<const Policy> victim,
                                              const PlanLibraryChoice& choice = {});

}  // namespace advshield
