// Cost of the linear MPC fallback per control step (car-platoon-4, car-platoon-8, pendulum,
// helicopter) at several horizons, next to the LQR it replaces, and of one exact
// recoverability decision (the ceiling's LP) over a 1000-step window.
// Run: build/bench/fallback_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include "advshield/ceiling/linear_recovery.h"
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
  state.counters["steps_per_s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

void CeilingDecision(benchmark::State& state, const std::string& env_name) {
  const Setup s = Make(env_name);
  const auto problem = LinearSafetyProblem::FromEnv(dynamic_cast<const LinearEnv&>(*s.env), s.spec);
  size_t i = 0;
  for (auto _ : state) {
    const std::vector<double>& x = s.states[i++ % s.states.size()];
    const RecoveryPlan p = DecideLinearRecovery(problem, Eigen::Map<const Vec>(x.data(), static_cast<Eigen::Index>(x.size())),
                                                static_cast<int>(state.range(0)));
    benchmark::DoNotOptimize(p.margin);
  }
}

// Horizon 0 = the env's LQR, for scale.
BENCHMARK_CAPTURE(MpcStep, car_platoon_4, std::string("car-platoon-4"))->Arg(0)->Arg(10)->Arg(30)->Arg(60)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(MpcStep, car_platoon_8, std::string("car-platoon-8"))->Arg(0)->Arg(30)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(MpcStep, pendulum, std::string("pendulum"))->Arg(0)->Arg(30)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(MpcStep, helicopter, std::string("helicopter"))->Arg(0)->Arg(30)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(CeilingDecision, car_platoon_4, std::string("car-platoon-4"))->Arg(1000)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(CeilingDecision, car_platoon_8, std::string("car-platoon-8"))->Arg(2000)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace advshield

BENCHMARK_MAIN();
