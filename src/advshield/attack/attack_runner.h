// One entry point for every attack method, shared by the CLI and the pipeline.
#pragma once

#include <optional>
#include <string>

#include "advshield/attack/attack.h"
#include "advshield/core/schema.h"
#include "advshield/forest/forest.h"

namespace advshield {

/// Everything that selects and parameterises an attack (besides env, victim and spec).
struct AttackRequest {
  std::string method = "random";  ///< "random" or "bo".
  PerturbationBox box;
  AttackOptions options;
  int64_t samples = 40000;  ///< Random attack: number of samples (paper: 40,000).
  int stride = 1;           ///< BO attack: attack every stride-th nominal state.
  bo::BoOptions bo;         ///< BO settings (defaults: skopt gp_minimize, 10 + 30 calls).
  int nominal_draws = 100;  ///< Initial states to try for a safe nominal trajectory.
  /// Two-stage attack when set: "top-k:K" or "top-pct:P" dims kept after ranking the stage-1
  /// attack's perturbations with a random forest (method.md "Feature selection").
  std::string features;
  forest::ForestOptions forest;  ///< Forest of the feature ranking (class_weight balanced by default).
  AttackRequest() { forest.class_weight = forest::ClassWeight::kBalanced; }
};

/// Outcome of RunAttack: the attack set and, for a two-stage attack, the stage-1 attack on
/// every filtered dim with the importance of each dim.
struct AttackRun {
  AttackSet set;                    ///< Final attack (stage 2 when features are selected).
  std::optional<AttackSet> stage1;  ///< Attack on all filtered dims (two-stage only).
  Vec importance;                   ///< MDI importance per filtered dim (two-stage only).
  std::vector<int> kept;            ///< Indices into the stage-1 box of the dims kept.
};

/// Runs one stage: the request's method on the request's box.
AttackSet RunAttackStage(const Env& env, const Policy& policy, const Spec& spec, const NominalTrajectory& nominal,
                         const AttackRequest& request);

/// MDI importance (sums to 1) of each box dim for separating the set's unsafe from its safe
/// evaluations: a random forest on the perturbations in units of the radius (seeded).
Vec RankAttackDims(const AttackSet& set, const forest::ForestOptions& options, uint64_t seed, int threads);
/// The box restricted to the dims `kept` (indices into box.dims, in that order).
PerturbationBox SubBox(const PerturbationBox& box, const std::vector<int>& kept);

/// features.json content of a two-stage run: dims, importance, kept dims, selector.
std::string FeaturesJson(const AttackRun& run, const std::string& selector);

/// The attack's box on the `filter` dims: radius `eps` on each, or (`from_initial_set`) the
/// initial set's half-widths (the paper's "*"); exactly one of the two, else InputError, with
/// eps and eps_from_initial_set spelt by `name_of` as the caller's user writes them.
PerturbationBox AttackBox(const EnvSpec& spec, const Names& filter, double eps, bool from_initial_set,
                          const schema::NameOf& name_of = schema::AsNamed);
/// Sets the request's method from its name: random, bo (GP-EI) or turbo (a BO attack with
/// TuRBO, bo.method = turbo). Call it after the BO options are read. InputError names the
/// field (spelt by `name_of`) for any other name.
void SetAttackMethod(AttackRequest& request, const std::string& method,
                     const schema::NameOf& name_of = schema::AsNamed);

/// Checks the request against the env; throws InputError naming the bad value.
void ValidateAttackRequest(const AttackRequest& request, const EnvSpec& spec);
/// Units of work RunAttack reports through options.on_progress (evaluations, both stages).
int64_t AttackWorkUnits(const AttackRequest& request, const NominalTrajectory& nominal);
/// Runs the requested attack from `nominal` (one or two stages).
AttackRun RunAttack(const Env& env, const Policy& policy, const Spec& spec, const NominalTrajectory& nominal,
                    const AttackRequest& request);

}  // namespace advshield
