// Speed of the f16-gcas model: one closed-loop derivative evaluation, and wall time per
// simulated second with each simulator (LQR from the nominal point, as check_gcas.py).
// Reference: the original Python takes ~6 ms per simulated second with Euler and ~51 us per
// derivative evaluation on this machine (issue 7); the goal is >= 100x faster.
#include <benchmark/benchmark.h>

#include "advshield/envs/f16/f16_gcas.h"
#include "advshield/envs/registry.h"
#include "advshield/policy/policy.h"

namespace advshield::f16 {
namespace {

void BM_ClosedLoopDerivative(benchmark::State& state) {
  GcasConfig cfg;
  cfg.aero = state.range(0) == 0 ? AeroModel::kMorelli : AeroModel::kStevens;
  auto x = NominalInitialState();
  double xd[kStates];
  for (auto _ : state) {
    benchmark::DoNotOptimize(x.data());
    ClosedLoopDerivatives(x.data(), GcasMode::kRoll, nullptr, cfg, xd);
    benchmark::DoNotOptimize(xd);
  }
  state.SetLabel(state.range(0) == 0 ? "morelli" : "stevens");
}
BENCHMARK(BM_ClosedLoopDerivative)->Arg(0)->Arg(1);

// One episode per iteration, as a monitored rollout runs it (observe, act, step, variables); the counters give seconds
// of wall time per simulated second
// ("cpu_per_sim_s": CPU seconds per simulated second, shown with a unit prefix) and derivative evaluations per
// simulated second.
void RunEpisodes(benchmark::State& state, const EnvOptions& options, int steps) {
  auto env = MakeEnv("f16-gcas", options);
  const auto policy = MakeBuiltinPolicy(*env, "lqr");
  auto& f16 = dynamic_cast<F16GcasEnv&>(*env);
  std::vector<double> obs(8), act(3), vars(env->Spec().NumVars());
  ActContext ctx;
  double sim_seconds = 0.0;
  const int64_t evals0 = f16.Evaluations();
  for (auto _ : state) {
    env->SetState(NominalInitialState());
    for (int k = 0; k < steps; ++k) {
      env->Observe(obs);
      policy->Act(obs, act, ctx);
      env->Step(act);
      env->Variables(vars);  // what a monitored rollout also evaluates (Nz, ps rate)
    }
    sim_seconds += steps * 0.01;
  }
  state.counters["cpu_per_sim_s"] =
      benchmark::Counter(sim_seconds, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["evals_per_sim_s"] = static_cast<double>(f16.Evaluations() - evals0) / sim_seconds;
}

void BM_EulerEpisode20s(benchmark::State& state) { RunEpisodes(state, {{"sim", "euler"}}, 2000); }
void BM_Rk45DenseEpisode15s(benchmark::State& state) { RunEpisodes(state, {{"sim", "rk45"}, {"llc", "lqr"}}, 1500); }
void BM_Rk45HoldEpisode15s(benchmark::State& state) { RunEpisodes(state, {{"sim", "rk45"}}, 1500); }
BENCHMARK(BM_EulerEpisode20s)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Rk45DenseEpisode15s)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Rk45HoldEpisode15s)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace advshield::f16

BENCHMARK_MAIN();
