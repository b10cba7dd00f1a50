// One entry point for every attack method, shared by the CLI and the pipeline.
#pragma once

#include <string>

#include "advshield/attack/attack.h"

namespace advshield {

/// Everything that selects and parameterises an attack (besides env, victim and spec).
struct AttackRequest {
  std::string method = "random";  ///< "random" or "bo".
  PerturbationBox box;
  AttackOptions options;
  int64_t samples = 40000;  ///< Random attack: number of samples (paper: 40,000).
  int stride = 1;           ///< BO attack: attack every stride-th nominal state.
  int bo_calls = 40;        ///< BO evaluations per attacked state (paper: 40).
  int bo_initial = 10;      ///< BO random initial points per state (paper: 10).
  int nominal_draws = 100;  ///< Initial states to try for a safe nominal trajectory.
};

/// Checks the request against the env; throws InputError naming the bad value.
void ValidateAttackRequest(const AttackRequest& request, const EnvSpec& spec);
/// Units of work RunAttack reports through options.on_progress (evaluations).
int64_t AttackWorkUnits(const AttackRequest& request, const NominalTrajectory& nominal);
/// Runs the requested attack from `nominal`.
AttackSet RunAttack(const Env& env, const Policy& policy, const Spec& spec, const NominalTrajectory& nominal,
                    const AttackRequest& request);

}  // namespace advshield
