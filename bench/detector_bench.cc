// Detector inference per observation (docs/detector.md "Scores and margin"): the margin call a
// shield makes at every rollout step. MLP: the paper's obs x 128 x 128 x 128 x 2 ReLU network
// with random weights; forest: 100 trees, max depth 50, fitted on n = 20000 noisy rows.
#include <benchmark/benchmark.h>

#include <fmt/format.h>

#include <cmath>

#include "advshield/core/rng.h"
#include "advshield/shield/detector.h"

namespace {

using namespace advshield;

RowMat Inputs(int64_t n, int d, uint64_t seed) {
  Rng rng(seed);
  RowMat x(n, d);
  for (int64_t i = 0; i < x.size(); ++i) x.data()[i] = rng.Uniform(-1.0, 1.0);
  return x;
}

// Arg: obs dim.
void BM_MlpDetectorMargin(benchmark::State& state) {
  const int d = static_cast<int>(state.range(0));
  Rng rng(1);
  MlpPolicyData net;
  int in = d;
  for (int out : {128, 128, 128, 2}) {
    MatF w(out, in);
    for (int i = 0; i < w.size(); ++i) w.data()[i] = static_cast<float>(rng.Normal() / std::sqrt(in));
    net.weights.push_back(w);
    net.biases.push_back(VecF::Zero(out));
    net.activations.push_back(out == 2 ? Activation::kIdentity : Activation::kRelu);
    in = out;
  }
  net.normalize_obs = true;
  net.obs_mean = Vec::Zero(d);
  net.obs_var = Vec::Ones(d);
  net.squash = OutputSquash::kNone;
  const auto det = MakeMlpDetector(net);
  const RowMat x = Inputs(1024, d, 2);
  int64_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(det->Margin(std::span<const double>(x.row(i & 1023).data(), d)));
    ++i;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_MlpDetectorMargin)->Arg(2)->Arg(16)->Arg(64);

// Arg: obs dim.
void BM_ForestDetectorMargin(benchmark::State& state) {
  const int d = static_cast<int>(state.range(0));
  DetectorDataset data;
  data.env = "bench";
  data.obs = Inputs(20000, d, 3);
  Rng rng(4);
  for (int64_t r = 0; r < data.obs.rows(); ++r) {
    data.labels.push_back(data.obs(r, 0) + 0.5 * data.obs(r, 1 % d) + 0.3 * rng.Normal() > 0.4 ? kUnsafeLabel
                                                                                               : kSafeLabel);
  }
  for (int j = 0; j < d; ++j) data.obs_names.push_back(fmt::format("x{}", j));
  forest::ForestOptions o;
  o.threads = 0;
  const auto det = FitForestDetector(data, o, 5);
  const RowMat x = Inputs(1024, d, 6);
  int64_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(det->Margin(std::span<const double>(x.row(i & 1023).data(), d)));
    ++i;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_ForestDetectorMargin)->Arg(2)->Arg(16);

}  // namespace
BENCHMARK_MAIN();
