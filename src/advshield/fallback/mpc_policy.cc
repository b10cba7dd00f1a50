#include "advshield/fallback/mpc_policy.h"

#include <fmt/format.h>

#include "advshield/ceiling/linear_recovery.h"
#include "advshield/core/error.h"
#include "advshield/envs/classic/linear_env.h"

namespace advshield {

namespace {

class LinearMpcPolicy final : public Policy {
 public:
  LinearMpcPolicy(LinearSafetyProblem problem, MpcOptions options, std::string env_name)
      : problem_(std::move(problem)), opt_(options), env_name_(std::move(env_name)) {
    objective_.margin_cap = opt_.margin;
    objective_.action_l1 = opt_.action_weight;
    objective_.include_start = false;
    objective_.per_step_weight = 1.0;
  }
  int ObsDim() const override { return problem_.StateDim(); }
  int ActionDim() const override { return problem_.ActionDim(); }
  std::string Describe() const override {
    return fmt::format("mpc (linear program over {} steps of {}'s model, spec as constraints, margin {}, action price {})",
                       opt_.horizon, env_name_, opt_.margin, opt_.action_weight);
  }
  void Act(std::span<const double> obs, std::span<double> action, ActContext&) const override {
    const Vec x = Eigen::Map<const Vec>(obs.data(), static_cast<Eigen::Index>(obs.size()));
    // Held at a safe equilibrium when possible (recursively feasible), else the best slack.
    RecoveryPlan plan = SolveRecoveryLp(problem_, x, opt_.horizon, true, objective_);
    if (!plan.recoverable) plan = SolveRecoveryLp(problem_, x, opt_.horizon, false, objective_);
    for (int j = 0; j < ActionDim(); ++j) {
      action[static_cast<size_t>(j)] = plan.actions.rows() > 0 ? plan.actions(0, j) : 0.0;
    }
  }

 private:
  LinearSafetyProblem problem_;
  MpcOptions opt_;
  RecoveryObjective objective_;
  std::string env_name_;
};

}  // namespace

std::unique_ptr<Policy> MakeLinearMpcPolicy(const Env& env, const Spec& spec, const MpcOptions& options) {
  const auto* linear = dynamic_cast<const LinearEnv*>(&env);
  if (linear == nullptr) {
    ThrowInput("the mpc fallback needs a linear env (pendulum, car-platoon-4, car-platoon-8, helicopter); '{}' is not one",
               env.Spec().name);
  }
  if (options.horizon < 1 || !(options.margin > 0.0) || !(options.action_weight >= 0.0)) {
    ThrowInput("mpc settings: horizon {} must be >= 1, margin {} > 0 and action weight {} >= 0", options.horizon,
               options.margin, options.action_weight);
  }
  return std::make_unique<LinearMpcPolicy>(LinearSafetyProblem::FromEnv(*linear, spec), options, env.Spec().name);
}

std::unique_ptr<Policy> ResolveFallbackPolicy(const std::string& arg, const Env& env, const Spec& spec,
                                              const MpcOptions& mpc) {
  if (arg == "mpc") return MakeLinearMpcPolicy(env, spec, mpc);
  return ResolvePolicy(arg, env);
}

}  // namespace advshield
