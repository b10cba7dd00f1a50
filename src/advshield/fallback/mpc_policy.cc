#include "advshield/fallback/mpc_policy.h"

#include <fmt/format.h>

#include <algorithm>
#include <filesystem>
#include <typeindex>
#include <vector>

#include "advshield/ceiling/linear_recovery.h"
#include "advshield/ceiling/offset_search.h"
#include "advshield/core/error.h"
#include "advshield/envs/classic/linear_env.h"
#include "advshield/fallback/plan_library.h"
#include "advshield/fallback/plant_workers.h"
#include "advshield/io/json_schema.h"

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
    return fmt::format(
        "mpc (linear program over {} steps of {}'s model, spec as constraints, margin {}, action price {})",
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

/// The offset search that the sampling MPC runs at every step.
SamplingOptions SearchOptions(const MpcOptions& o) {
  SamplingOptions s;
  s.samples = o.samples;
  s.iterations = o.iterations;
  s.elites = o.elites;
  s.knots = o.knots;
  s.plan_steps = o.plan_steps > 0 ? std::min(o.plan_steps, o.horizon) : o.horizon;
  s.init_std = o.init_std;
  s.offset_weight = o.offset_weight;
  return s;
}

class SamplingMpcPolicy final : public Policy {
 public:
  SamplingMpcPolicy(const Env& env, const Spec& spec, std::shared_ptr<const Policy> base, MpcOptions options)
      : env_name_(env.Spec().name),
        spec_(spec),
        base_(std::move(base)),
        opt_(options),
        search_(SearchOptions(options)) {}
  int ObsDim() const override { return base_->ObsDim(); }
  int ActionDim() const override { return base_->ActionDim(); }
  std::string Describe() const override {
    return fmt::format(
        "mpc (sampling: {} x {} plans over {} steps of {}, {} offset knots over the first {} around [{}], margin "
        "{}{}{})",
        opt_.iterations, opt_.samples, opt_.horizon, env_name_, opt_.knots, search_.plan_steps, base_->Describe(),
        opt_.margin, opt_.warm_start ? ", warm-started" : "",
        opt_.offset_weight > 0 ? fmt::format(", smallest correction (weight {})", opt_.offset_weight) : "");
  }
  void Act(std::span<const double>, std::span<double> action, ActContext& ctx) const override {
    if (ctx.plant == nullptr) {
      ThrowInput(
          "the sampling MPC acts on the state of the env it controls, and this caller gave none; run it inside "
          "advshield's rollouts, attacks or evaluations");
    }
    if (ctx.plant->Spec().name != env_name_) {
      ThrowInput("the sampling MPC was built for env '{}' but controls '{}'", env_name_, ctx.plant->Spec().name);
    }
    std::unique_ptr<Worker> w = Take(*ctx.plant);
    ctx.plant->Save(w->start);
    const uint64_t seed = ctx.rng.Next(), policy_seed = ctx.rng.Next();
    LastPlan* last = opt_.warm_start ? Memory(ctx) : nullptr;
    // The last plan warm-starts this one when the plant is exactly where that plan's first
    // action led, or when that plan was made at the episode's previous step (another controller,
    // such as a DAgger student, applied its own action in between); otherwise the search starts
    // cold.
    const bool warm =
        last != nullptr && (last->next_state.data == w->start.data || (ctx.step > 0 && ctx.step == last->step + 1));
    const OffsetSearch::Outcome& o = w->search.Run(w->start, opt_.horizon, seed, policy_seed, opt_.margin, opt_.margin,
                                                   warm ? &last->offsets : nullptr);
    for (int j = 0; j < ActionDim(); ++j) action[static_cast<size_t>(j)] = o.actions(0, j);
    if (last != nullptr) {
      last->offsets = o.offsets;
      last->step = ctx.step;
      w->search.StepFirstAction(w->start, last->next_state);
    }
    Give(std::move(w));
  }

 private:
  // The episode's last plan: its offsets and the state its first action leads to (empty
  // before the first plan, so it matches no plant state).
  struct LastPlan final : ControllerMemory {
    explicit LastPlan(const void* owner) : ControllerMemory(owner) {}
    Vec offsets;
    SimState next_state;
    int64_t step = -2;  // ActContext::step of the plan (-2: none yet)
  };
  LastPlan* Memory(ActContext& ctx) const {
    if (ctx.memory == nullptr || ctx.memory->Owner() != this) ctx.memory = std::make_unique<LastPlan>(this);
    return static_cast<LastPlan*>(ctx.memory.get());
  }

  // A worker plans on its own clone of the plant (so a wrapped env, such as the training
  // system of the auxiliary policy, restores its own snapshots).
  struct Worker {
    Worker(const Env& plant, const Spec& spec, const Policy* base, const SamplingOptions& o)
        : plant_type(typeid(plant)), search(plant, spec, {base}, o) {}
    std::type_index plant_type;
    OffsetSearch search;
    SimState start;
  };
  // One worker per concurrent caller and plant type, reused (no allocation once every thread
  // has one).
  std::unique_ptr<Worker> Take(const Env& plant) const {
    return workers_.Take(plant, [&](const Env& p) { return std::make_unique<Worker>(p, spec_, base_.get(), search_); });
  }
  void Give(std::unique_ptr<Worker> w) const { workers_.Give(std::move(w)); }

  std::string env_name_;  // the env it plans for (workers clone the plant itself)
  Spec spec_;
  std::shared_ptr<const Policy> base_;
  MpcOptions opt_;
  SamplingOptions search_;
  PlantWorkers<Worker> workers_;
};

void CheckMpcOptions(const MpcOptions& o) { schema::Validate(o, "mpc settings"); }

}  // namespace

std::unique_ptr<Policy> MakeLinearMpcPolicy(const Env& env, const Spec& spec, const MpcOptions& options) {
  const auto* linear = dynamic_cast<const LinearEnv*>(&env);
  if (linear == nullptr) {
    ThrowInput(
        "the mpc fallback needs a linear env (pendulum, car-platoon-4, car-platoon-8, helicopter); '{}' is not one",
        env.Spec().name);
  }
  CheckMpcOptions(options);
  return std::make_unique<LinearMpcPolicy>(LinearSafetyProblem::FromEnv(*linear, spec), options, env.Spec().name);
}

std::unique_ptr<Policy> MakeSamplingMpcPolicy(const Env& env, const Spec& spec, std::shared_ptr<const Policy> base,
                                              const MpcOptions& options) {
  CheckMpcOptions(options);
  ADVSHIELD_CHECK(base != nullptr);
  CheckPolicyFits(*base, env.Spec(), "the sampling MPC's base controller");
  return std::make_unique<SamplingMpcPolicy>(env, spec, std::move(base), options);
}

bool UsesLinearMpc(const Env& env, const Spec& spec) {
  return dynamic_cast<const LinearEnv*>(&env) != nullptr && spec.AffineConjunction();
}

nlohmann::json MpcSettingsJson(const MpcOptions& o, bool linear) {
  nlohmann::json j = schema::ToKeyJson(o);
  // Each kind keeps the settings it depends on.
  if (linear) return {{"horizon", j["horizon"]}, {"margin", j["margin"]}, {"action_weight", j["action_weight"]}};
  j.erase("action_weight");
  return j;
}

bool IsPlanLibraryArg(const std::string& arg) { return std::filesystem::path(arg).extension() == ".h5"; }

std::unique_ptr<Policy> ResolveFallbackPolicy(const std::string& arg, const Env& env, const Spec& spec,
                                              const MpcOptions& mpc, std::shared_ptr<const Policy> victim,
                                              const PlanLibraryChoice& choice) {
  const bool library = IsPlanLibraryArg(arg);
  if ((choice.scorer != nullptr || choice.search.samples > 0 || choice.search.replan != "hand-over" ||
       choice.search.pick != "first") &&
      !library) {
    ThrowInput(
        "a plan scorer, a plan search, re-planning at every step and picking the smallest plan belong to a plan "
        "library, but the fallback '{}' is not a library; give a sampling ceiling's ceiling.h5 as the fallback",
        arg);
  }
  if (library) {
    // A sampling ceiling's file: its certified plans as a library (docs/fallbacks.md "Plan library").
    PlanLibraryOptions o;
    o.neighbours = mpc.samples;
    o.lookahead = choice.scorer != nullptr ? choice.scorer_lookahead : mpc.horizon;
    o.margin = mpc.margin;
    o.scorer = choice.scorer;
    o.search_samples = choice.search.samples;
    o.search_iterations = choice.search.iterations;
    o.search_start = choice.search.start;
    o.replan_every_step = choice.search.replan == "every-step";
    o.pick_smallest = choice.search.pick == "smallest";
    return MakePlanLibraryPolicy(env, spec, std::move(victim), PlanLibraryOfCeiling(LoadCeiling(arg), arg), o);
  }
  if (arg != "mpc") return ResolvePolicy(arg, env);
  if (UsesLinearMpc(env, spec)) return MakeLinearMpcPolicy(env, spec, mpc);
  return MakeSamplingMpcPolicy(env, spec, std::move(victim), mpc);
}

}  // namespace advshield
