// Attack overhead: CPU time per simulated env step of the random and BO attacks, against plain
// rollouts (RunEpisode from a reset state) of exactly the same step counts.
// Run: build/bench/attack_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include "advshield/attack/attack.h"
#include "advshield/envs/registry.h"

namespace advshield {
namespace {

struct Setup {
  std::unique_ptr<Env> env;
  std::unique_ptr<Policy> policy;
  Spec spec;
  NominalTrajectory nominal;
  PerturbationBox box;
};

Setup Make(const std::string& env_name, const std::string& policy_name, double eps) {
  Setup s{MakeEnv(env_name), nullptr, {}, {}, {}};
  s.policy = ResolvePolicy(policy_name, *s.env);
  s.spec = Spec::Parse(s.env->Spec().default_spec, s.env->Spec().variables);
  s.nominal = MakeNominal(*s.env, *s.policy, s.spec, 1);
  s.box = MakeBox(s.env->Spec(), s.env->Spec().default_filter, eps);
  return s;
}

void SetStepCounters(benchmark::State& state, int64_t steps) {
  state.counters["env_steps_per_s"] = benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
  state.counters["ns_per_step"] =
      benchmark::Counter(static_cast<double>(steps) * 1e-9, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

// Plain rollouts of the given step counts, from reset states (no restore, perturbation or records).
int64_t PlainRollouts(const Setup& s, const std::vector<int>& steps) {
  RolloutWorkspace work(s.env->Spec());
  auto env = s.env->Clone();
  int64_t total = 0;
  for (size_t i = 0; i < steps.size(); ++i) {
    env->Reset(i);
    RolloutOptions ro;
    ro.steps = steps[i];
    ActContext ctx;
    total += RunEpisode(*env, *s.policy, s.spec, ro, ctx, work).steps;
  }
  return total;
}

std::vector<int> StepsOf(const AttackSet& set) {
  std::vector<int> steps;
  for (const auto& e : set.evals) steps.push_back(e.steps);
  return steps;
}

void BM_RandomAttack(benchmark::State& state, const std::string& env_name, const std::string& policy, double eps) {
  const Setup s = Make(env_name, policy, eps);
  AttackOptions o;
  int64_t steps = 0;
  for (auto _ : state) {
    o.seed++;
    steps += RandomAttack(*s.env, *s.policy, s.spec, s.nominal, s.box, 2000, o).env_steps;
  }
  SetStepCounters(state, steps);
}

void BM_PlainForRandom(benchmark::State& state, const std::string& env_name, const std::string& policy, double eps) {
  const Setup s = Make(env_name, policy, eps);
  AttackOptions o;
  const std::vector<int> steps = StepsOf(RandomAttack(*s.env, *s.policy, s.spec, s.nominal, s.box, 2000, o));
  int64_t total = 0;
  for (auto _ : state) total += PlainRollouts(s, steps);
  SetStepCounters(state, total);
}

void BM_BoAttack(benchmark::State& state, const std::string& env_name, const std::string& policy, double eps) {
  const Setup s = Make(env_name, policy, eps);
  AttackOptions o;
  int64_t steps = 0;
  for (auto _ : state) {
    o.seed++;
    steps += BoAttack(*s.env, *s.policy, s.spec, s.nominal, s.box, 25, bo::BoOptions{}, o).env_steps;
  }
  SetStepCounters(state, steps);
}

void BM_PlainForBo(benchmark::State& state, const std::string& env_name, const std::string& policy, double eps) {
  const Setup s = Make(env_name, policy, eps);
  AttackOptions o;
  const std::vector<int> steps = StepsOf(BoAttack(*s.env, *s.policy, s.spec, s.nominal, s.box, 25, bo::BoOptions{}, o));
  int64_t total = 0;
  for (auto _ : state) total += PlainRollouts(s, steps);
  SetStepCounters(state, total);
}

BENCHMARK_CAPTURE(BM_RandomAttack, platoon4_lqr, std::string("car-platoon-4"), std::string("lqr"), 0.1)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PlainForRandom, platoon4_lqr, std::string("car-platoon-4"), std::string("lqr"), 0.1)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_RandomAttack, f16_lqr, std::string("f16-gcas"), std::string("lqr"), 0.001)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PlainForRandom, f16_lqr, std::string("f16-gcas"), std::string("lqr"), 0.001)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BoAttack, platoon4_lqr, std::string("car-platoon-4"), std::string("lqr"), 0.1)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PlainForBo, platoon4_lqr, std::string("car-platoon-4"), std::string("lqr"), 0.1)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_BoAttack, f16_lqr, std::string("f16-gcas"), std::string("lqr"), 0.001)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_PlainForBo, f16_lqr, std::string("f16-gcas"), std::string("lqr"), 0.001)
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace advshield

BENCHMARK_MAIN();
