// Random forest fit and predict throughput (docs/benchmarks.md "Random forest").
// Data: n x d uniform features in [-1, 1], label = [x0 + 0.8 x1 - 0.5 x2^2 + 0.3 sin(3 x3)
// + N(0, 0.2^2) > 0.5] (about 25% positives, label noise so that full-depth trees are large).
#include <benchmark/benchmark.h>

#include <cmath>

#include "advshield/core/rng.h"
#include "advshield/forest/forest.h"

namespace {

using advshield::RowMat;
using advshield::forest::ForestOptions;
using advshield::forest::RandomForest;

struct Data {
  RowMat X;
  std::vector<int> y;
};

Data MakeData(int64_t n, int d, uint64_t seed) {
  advshield::Rng rng(seed);
  Data data{RowMat(n, d), std::vector<int>(n)};
  for (int64_t i = 0; i < n; ++i) {
    for (int j = 0; j < d; ++j) data.X(i, j) = rng.Uniform(-1.0, 1.0);
    const double s = data.X(i, 0) + 0.8 * data.X(i, 1) - 0.5 * data.X(i, 2) * data.X(i, 2) +
                     0.3 * std::sin(3.0 * data.X(i, 3)) + 0.2 * rng.Normal();
    data.y[i] = s > 0.5 ? 1 : 0;
  }
  return data;
}

// Args: n, d, trees, threads.
void BM_ForestFit(benchmark::State& state) {
  const Data data = MakeData(state.range(0), static_cast<int>(state.range(1)), 1);
  ForestOptions o;
  o.n_trees = static_cast<int>(state.range(2));
  o.threads = static_cast<int>(state.range(3));
  int64_t nodes = 0;
  int depth = 0;
  for (auto _ : state) {
    const RandomForest rf = RandomForest::Fit(data.X, data.y, o, 7);
    nodes = rf.NumNodes();
    depth = rf.MaxDepth();
    benchmark::DoNotOptimize(rf.FeatureImportances().data());
  }
  state.counters["nodes"] = static_cast<double>(nodes);
  state.counters["max_depth"] = depth;
  state.counters["trees/s"] =
      benchmark::Counter(static_cast<double>(o.n_trees) * state.iterations(), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ForestFit)
    ->Args({10000, 30, 100, 1})
    ->Args({100000, 30, 100, 1})
    ->Args({100000, 30, 100, 2})
    ->Unit(benchmark::kSecond)
    ->UseRealTime()
    ->Iterations(1);

// Single-sample PredictProba (the detector's per-step call) of a 100-tree forest.
// Args: n (training samples), d.
void BM_ForestPredictOne(benchmark::State& state) {
  const int d = static_cast<int>(state.range(1));
  const Data data = MakeData(state.range(0), d, 1);
  ForestOptions o;
  o.threads = 2;
  const RandomForest rf = RandomForest::Fit(data.X, data.y, o, 7);
  const Data query = MakeData(4096, d, 2);
  double proba[2];
  int64_t i = 0;
  for (auto _ : state) {
    rf.PredictProba(std::span<const double>(query.X.row(i & 4095).data(), d), proba);
    benchmark::DoNotOptimize(proba);
    ++i;
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["nodes"] = static_cast<double>(rf.NumNodes());
}
BENCHMARK(BM_ForestPredictOne)->Args({10000, 30})->Args({100000, 30})->Unit(benchmark::kMicrosecond);

// Batched PredictProba of 100k rows. Args: n (training samples), d, threads.
void BM_ForestPredictBatch(benchmark::State& state) {
  const int d = static_cast<int>(state.range(1));
  const Data data = MakeData(state.range(0), d, 1);
  ForestOptions o;
  o.threads = 2;
  const RandomForest rf = RandomForest::Fit(data.X, data.y, o, 7);
  const Data query = MakeData(100000, d, 2);
  for (auto _ : state) {
    RowMat p = rf.PredictProba(query.X, static_cast<int>(state.range(2)));
    benchmark::DoNotOptimize(p.data());
  }
  state.SetItemsProcessed(state.iterations() * query.X.rows());
}
BENCHMARK(BM_ForestPredictBatch)
    ->Args({100000, 30, 1})
    ->Args({100000, 30, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
