// Rollout throughput: env steps per second per core with the LQR controller in the loop,
// safety spec evaluated at every state (the hot loop of every attack).
// Run: build/bench/rollout_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include "advshield/envs/registry.h"
#include "advshield/rollout/rollout.h"

namespace advshield {
namespace {

void BM_RolloutLqr(benchmark::State& state, const std::string& env_name) {
  const auto env = MakeEnv(env_name);
  const auto policy = ResolvePolicy("lqr", *env);
  const Spec spec = Spec::Parse(env->Spec().default_spec, env->Spec().variables);
  RolloutWorkspace work(env->Spec());
  ActContext ctx;
  RolloutOptions opts;
  int64_t steps = 0;
  uint64_t seed = 0;
  for (auto _ : state) {
    env->Reset(seed++);
    const EpisodeResult r = RunEpisode(*env, *policy, spec, opts, ctx, work);
    steps += r.steps;
    benchmark::DoNotOptimize(r.min_robustness);
  }
  state.counters["env_steps_per_s"] = benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
  state.counters["horizon"] = env->Spec().horizon;
}

// Same, with the spec replaced by a trivial one: isolates the spec-evaluation cost.
void BM_StepOnly(benchmark::State& state, const std::string& env_name) {
  const auto env = MakeEnv(env_name);
  const auto policy = ResolvePolicy("lqr", *env);
  std::vector<double> obs(env->Spec().ObsDim()), act(env->Spec().ActionDim());
  ActContext ctx;
  int64_t steps = 0;
  env->Reset(1);
  for (auto _ : state) {
    env->Observe(obs);
    policy->Act(obs, act, ctx);
    benchmark::DoNotOptimize(env->Step(act));
    if (++steps % env->Spec().horizon == 0) env->Reset(static_cast<uint64_t>(steps));
  }
  state.counters["env_steps_per_s"] = benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
}

BENCHMARK_CAPTURE(BM_RolloutLqr, pendulum, std::string("pendulum"));
BENCHMARK_CAPTURE(BM_RolloutLqr, car_platoon_4, std::string("car-platoon-4"));
BENCHMARK_CAPTURE(BM_RolloutLqr, car_platoon_8, std::string("car-platoon-8"));
BENCHMARK_CAPTURE(BM_RolloutLqr, helicopter, std::string("helicopter"));
BENCHMARK_CAPTURE(BM_StepOnly, pendulum, std::string("pendulum"));
BENCHMARK_CAPTURE(BM_StepOnly, helicopter, std::string("helicopter"));

}  // namespace
}  // namespace advshield

BENCHMARK_MAIN();
