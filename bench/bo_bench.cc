// Speed of the BO engine's parts: likelihood evaluation and fit, blocked EI screening, whole runs.
// Run: build/bench/bo_bench --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <cmath>

#include "advshield/bo/acquisition.h"
#include "advshield/bo/bo.h"
#include "advshield/bo/gp.h"
#include "advshield/bo/test_functions.h"
#include "advshield/core/rng.h"

namespace advshield::bo {
namespace {

// n points of Hartmann-6 (d = 6) or Branin (d = 2) in normalised coordinates.
void Data(int d, int n, Mat* u, Vec* y) {
  const TestFunction t = MakeTestFunction(d == 2 ? "branin" : "hartmann6");
  Rng rng(1);
  u->resize(d, n);
  y->resize(n);
  Vec x(d);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < d; ++j) {
      (*u)(j, i) = rng.Uniform();
      x[j] = t.low[j] + (*u)(j, i) * (t.high[j] - t.low[j]);
    }
    (*y)[i] = t(std::span<const double>(x.data(), d));
  }
}

void BM_LogMarginalLikelihoodWithGradient(benchmark::State& state) {
  const int d = static_cast<int>(state.range(0)), n = static_cast<int>(state.range(1));
  Mat u;
  Vec y;
  Data(d, n, &u, &y);
  Gp gp;
  gp.SetData(u, y);
  Vec theta = Vec::Constant(gp.NumHyper(), -0.5), grad;
  for (auto _ : state) benchmark::DoNotOptimize(gp.LogMarginalLikelihood(theta, &grad));
}
BENCHMARK(BM_LogMarginalLikelihoodWithGradient)->Args({2, 10})->Args({2, 40})->Args({6, 40})->Args({20, 40});

void BM_FitThreeStarts(benchmark::State& state) {
  const int d = static_cast<int>(state.range(0)), n = static_cast<int>(state.range(1));
  Mat u;
  Vec y;
  Data(d, n, &u, &y);
  Gp gp;
  gp.SetData(u, y);
  Vec lb, ub;
  Gp::LogBounds(GpOptions{}, d, &lb, &ub);
  std::vector<Vec> starts{gp.DefaultTheta(), 0.3 * lb + 0.7 * ub, 0.8 * lb + 0.2 * ub};
  int evals = 0;
  for (auto _ : state) benchmark::DoNotOptimize(gp.Fit(starts, &evals));
  state.counters["lml_evals"] = evals;
}
BENCHMARK(BM_FitThreeStarts)->Args({2, 20})->Args({2, 39})->Args({6, 39})->Unit(benchmark::kMicrosecond);

void BM_MaximizeEi(benchmark::State& state) {
  const int d = static_cast<int>(state.range(0)), n = static_cast<int>(state.range(1));
  Mat u;
  Vec y;
  Data(d, n, &u, &y);
  Gp gp;
  gp.SetData(u, y);
  gp.Fit({gp.DefaultTheta()});
  AcquisitionOptions a;
  Rng rng(2);
  double exact = 0.0;
  for (auto _ : state) {
    const Proposal p = MaximizeEi(gp, y.minCoeff(), a, rng);
    exact += p.exact_candidates;
    benchmark::DoNotOptimize(p);
  }
  state.counters["exact_sigma_share"] = exact / (static_cast<double>(a.n_candidates) * state.iterations());
  state.counters["candidates/s"] =
      benchmark::Counter(static_cast<double>(a.n_candidates) * state.iterations(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_MaximizeEi)->Args({2, 20})->Args({2, 39})->Args({6, 39})->Unit(benchmark::kMicrosecond);

void BM_Minimize40Calls(benchmark::State& state) {
  const TestFunction t = MakeTestFunction(state.range(0) == 0 ? "branin" : "hartmann6");
  uint64_t seed = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        Minimize([&t](std::span<const double> x) { return t(x); }, t.low, t.high, BoOptions{}, seed++));
  }
}
BENCHMARK(BM_Minimize40Calls)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace advshield::bo

BENCHMARK_MAIN();
