#include "advshield/attack/attack_runner.h"

#include "advshield/core/error.h"

namespace advshield {

void ValidateAttackRequest(const AttackRequest& r, const EnvSpec& spec) {
  if (r.method != "random" && r.method != "bo") ThrowInput("--method {} is not accepted; use random or bo", r.method);
  if (r.box.Dim() == 0) ThrowInput("the attack filter of env '{}' is empty; name at least one dim", spec.name);
  for (Eigen::Index j = 0; j < r.box.radius.size(); ++j) {
    if (!std::isfinite(r.box.radius[j]) || r.box.radius[j] <= 0.0) {
      ThrowInput("perturbation radius {} on dim '{}' must be finite and > 0", r.box.radius[j], r.box.names[j]);
    }
  }
  if (r.samples < 1) ThrowInput("--samples {} must be at least 1", r.samples);
  if (r.stride < 1) ThrowInput("--stride {} must be at least 1", r.stride);
  if (r.bo_initial < 1) ThrowInput("--initial {} must be at least 1", r.bo_initial);
  if (r.bo_calls < r.bo_initial) {
    ThrowInput("--calls {} is less than --initial {}; BO needs calls >= initial points", r.bo_calls, r.bo_initial);
  }
  if (r.options.horizon < -1 || r.options.horizon == 0) {
    ThrowInput("--horizon {} must be -1 (the remaining steps) or a positive step count", r.options.horizon);
  }
  if (r.nominal_draws < 1) ThrowInput("--nominal-draws {} must be at least 1", r.nominal_draws);
}

int64_t AttackWorkUnits(const AttackRequest& r, const NominalTrajectory& nominal) {
  if (r.method == "random") return r.samples;
  const int64_t states = (nominal.Horizon() + r.stride - 1) / r.stride;
  return states * r.bo_calls;
}

AttackSet RunAttack(const Env& env, const Policy& policy, const Spec& spec, const NominalTrajectory& nominal,
                    const AttackRequest& r) {
  ValidateAttackRequest(r, env.Spec());
  if (r.method == "random") return RandomAttack(env, policy, spec, nominal, r.box, r.samples, r.options);
  ThrowInput("--method bo is not available in this build yet");
}

}  // namespace advshield
