// Cost of the linear MPC fallback per control step (car-platoon-4, car-platoon-8, pendulum,
// helicopter) at several horizons, next to the LQR it replaces; of the sampling MPC on Hopper
// around the committed hopper-ppo victim, from states where the victim's plan holds (one
// simulated plan) and from perturbed ones (up to samples x iterations plans); and of one exact
// recoverability decision (the ceiling's LP) over a 1000-step window.
// Run: build/bench/fallback_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include "advshield/ceiling/linear_recovery.h"
#include "advshield/core/rng.h"
#include "advshield/envs/classic/linear_env.h"
#include "advshield/envs/registry.h"
#include "advshield/fallback/mpc_policy.h"

namespace advshield {
namespace {

struct Setup {
  std::unique_ptr<Env> env;
  Spec spec;
  std::vector<std::vector<double>> states;  ///< Start states of the measured steps.
};

Setup Make(const std::string& env_name) {
  Setup s{MakeEnv(env_name), {}, {}};
  s.spec = Spec::Parse(s.env->Spec().default_spec, s.env->Spec().variables);
  for (uint64_t i = 0; i < 16; ++i) {
    s.env->Reset(i);
    std::vector<double> x(static_cast<size_t>(s.env->Spec().StateDim()));
    s.env->GetState(x);
    s.states.push_back(x);
  }
  return s;
}

void MpcStep(benchmark::State& state, const std::string& env_name) {
  const Setup s = Make(env_name);
  MpcOptions o;
  o.horizon = static_cast<int>(state.range(0));
  const auto mpc = o.horizon > 0 ? MakeLinearMpcPolicy(*s.env, s.spec, o) : ResolvePolicy("lqr", *s.env);
  std::vector<double> action(static_cast<size_t>(s.env->Spec().ActionDim()));
  ActContext ctx;
  size_t i = 0;
  for (auto _ : state) {
    mpc->Act(s.states[i++ % s.states.size()], action, ctx);
    benchmark::DoNotOptimize(action.data());
  }
  state.counters["steps_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

// Hopper states: resets (arg 0) or resets moved by a uniform +-0.11 perturbation of every
// attack coordinate (arg 1, the hopper rows' eps), each stepped 20 times by the victim first;
// arg 2 asks for an unreachable margin, so every plan is simulated (the worst case).
void SamplingMpcStep(benchmark::State& state) {
  const Setup s = Make("hopper");
  const std::shared_ptr<const Policy> victim =
      ResolvePolicy(std::string(ADVSHIELD_SOURCE_DIR) + "/zoo/hopper-ppo/hopper-ppo.policy", *s.env);
  MpcOptions o;
  o.horizon = static_cast<int>(state.range(1));
  if (state.range(0) == 2) o.margin = 1e9;
  const auto mpc = MakeSamplingMpcPolicy(*s.env, s.spec, victim, o);
  const EnvSpec& es = s.env->Spec();
  std::vector<std::unique_ptr<Env>> plants;
  std::vector<double> obs(static_cast<size_t>(es.ObsDim())), action(static_cast<size_t>(es.ActionDim()));
  std::vector<int> dims(static_cast<size_t>(es.AttackDim()));
  for (int d = 0; d < es.AttackDim(); ++d) dims[static_cast<size_t>(d)] = d;
  ActContext warm;
  for (uint64_t i = 0; i < 16; ++i) {
    auto env = s.env->Clone();
    env->Reset(i);
    for (int t = 0; t < 20; ++t) {
      env->Observe(obs);
      victim->Act(obs, action, warm);
      env->Step(action);
    }
    if (state.range(0) >= 1) {
      Rng rng(i);
      std::vector<double> delta(dims.size());
      for (double& d : delta) d = rng.Uniform(-0.11, 0.11);
      env->Perturb(dims, delta);
    }
    plants.push_back(std::move(env));
  }
  ActContext ctx;
  size_t i = 0;
  for (auto _ : state) {
    const Env& plant = *plants[i++ % plants.size()];
    ctx.plant = &plant;
    plant.Observe(obs);
    mpc->Act(obs, action, ctx);
    benchmark::DoNotOptimize(action.data());
  }
  state.counters["steps_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

void CeilingDecision(benchmark::State& state, const std::string& env_name) {
  const Setup s = Make(env_name);
  const auto problem = LinearSafetyProblem::FromEnv(dynamic_cast<const LinearEnv&>(*s.env), s.spec);
  size_t i = 0;
  for (auto _ : state) {
    const std::vector<double>& x = s.states[i++ % s.states.size()];
    const RecoveryPlan p =
        DecideLinearRecovery(problem, Eigen::Map<const Vec>(x.data(), static_cast<Eigen::Index>(x.size())),
                             static_cast<int>(state.range(0)));
    benchmark::DoNotOptimize(p.margin);
  }
}

// Horizon 0 = the env's LQR, for scale.
BENCHMARK_CAPTURE(MpcStep, car_platoon_4, std::string("car-platoon-4"))
    ->Arg(0)
    ->Arg(10)
    ->Arg(30)
    ->Arg(60)
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(MpcStep, car_platoon_8, std::string("car-platoon-8"))->Arg(0)->Arg(30)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(MpcStep, pendulum, std::string("pendulum"))->Arg(0)->Arg(30)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(MpcStep, helicopter, std::string("helicopter"))->Arg(0)->Arg(30)->Unit(benchmark::kMicrosecond);
// {0 = resets, 1 = perturbed by eps 0.11, 2 = every plan simulated} x horizon.
BENCHMARK(SamplingMpcStep)
    ->Args({0, 20})
    ->Args({1, 20})
    ->Args({1, 60})
    ->Args({2, 20})
    ->Args({2, 60})
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(CeilingDecision, car_platoon_4, std::string("car-platoon-4"))
    ->Arg(1000)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(CeilingDecision, car_platoon_8, std::string("car-platoon-8"))
    ->Arg(2000)
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace advshield

BENCHMARK_MAIN();
