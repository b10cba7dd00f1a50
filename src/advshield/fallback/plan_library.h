// A fallback that chooses among stored correction plans (docs/fallbacks.md "Plan library"):
// the certificates of a sampling ceiling, each a few constant offsets to the victim's action,
// keyed by the observation they rescued. At a hand-over it looks up the plans of the nearest
// stored observations, checks them on a copy of the plant, and flies the first that holds.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "advshield/ceiling/ceiling.h"
#include "advshield/core/types.h"
#include "advshield/envs/env.h"
#include "advshield/policy/policy.h"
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

/// How the plan library chooses at a hand-over.
struct PlanLibraryOptions {
  int neighbours = 16;   ///< Stored plans tried, nearest first (standardised observations).
  int lookahead = 250;   ///< Steps each is simulated from the plant's state.
  double margin = 0.05;  ///< A plan whose look-ahead robustness exceeds this is flown at once.
};

/// The plan-library fallback correcting `victim` on `env` for `spec`. Each step it acts as
/// the victim plus the current plan's offset (clipped to the action bounds). It chooses a
/// plan when it has none, when the last call was not the episode's previous step, or when the
/// plan's steps are used up: the victim alone first, then the `neighbours` nearest stored
/// plans, each simulated for `lookahead` steps on its own copy of the plant; the first whose
/// robustness stays above `margin` is flown, else the best-scored one (steps survived, then
/// robustness). It reads the plant from ActContext::plant, as the sampling MPC does.
/// Thread-safe. InputError for bad options or a library of another size.
std::unique_ptr<Policy> MakePlanLibraryPolicy(const Env& env, const Spec& spec, std::shared_ptr<const Policy> victim,
                                              PlanLibrary library, const PlanLibraryOptions& options);

}  // namespace advshield
