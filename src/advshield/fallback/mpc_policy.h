// Model-predictive fallbacks (docs/fallbacks.md): controllers that plan from the current
// state with the env's own model and the safety spec as constraints, usable wherever a
// Policy is (the shield's auxiliary policy, attacks, evaluations).
#pragma once

#include <memory>

#include "advshield/envs/env.h"
#include "advshield/policy/policy.h"
#include "advshield/spec/spec.h"

namespace advshield {

/// Receding-horizon LP controller of a linear env (docs/fallbacks.md): at every step it plans
/// `horizon` actions that maximise the smallest slack of the spec's predicates, capped at
/// `margin`, minus `action_weight` times the summed |u|, with the final state held at a safe
/// equilibrium when that is feasible, and applies the first one.
struct MpcOptions {
  int horizon = 20;            ///< Planned steps.
  double margin = 0.05;        ///< Slack (spec units) beyond which safety is not pushed further.
  double action_weight = 1e-4; ///< Price of sum |u| in the objective (smooth, economical actions).
};

/// The linear MPC of `env` (a linear env) for `spec` (a conjunction of affine predicates).
/// Throws InputError naming the env or the spec when they do not qualify, or for bad options.
std::unique_ptr<Policy> MakeLinearMpcPolicy(const Env& env, const Spec& spec, const MpcOptions& options);

/// A fallback argument: "mpc" (the MPC above, with `mpc`), else anything ResolvePolicy takes.
std::unique_ptr<Policy> ResolveFallbackPolicy(const std::string& arg, const Env& env, const Spec& spec,
                                              const MpcOptions& mpc);

}  // namespace advshield
