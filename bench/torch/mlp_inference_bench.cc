// Policy inference at batch 1 (and 256): the hand-written float Eigen forward pass against
// libtorch on the same weights. One libtorch thread, as in rollouts.
//   build/bench/mlp_inference_bench
#include <benchmark/benchmark.h>

#include "advshield/learn/nets.h"

namespace {

using advshield::ActContext;
using advshield::Activation;
using advshield::MlpPolicy;
using advshield::MlpPolicyData;
using advshield::OutputSquash;

struct Arch {
  int in, hidden, out;
};
const Arch kArchs[] = {{2, 64, 1}, {17, 256, 6}};

advshield::learn::Mlp MakeNet(const Arch& a) {
  torch::manual_seed(0);
  return advshield::learn::Mlp(a.in, std::vector<int>{a.hidden, a.hidden}, a.out, Activation::kTanh);
}

void BM_EigenAct(benchmark::State& state) {
  const Arch a = kArchs[state.range(0)];
  auto net = MakeNet(a);
  MlpPolicyData d;
  advshield::learn::ExportMlp(*net, d);
  d.squash = OutputSquash::kTanh;
  d.action_low = advshield::Vec::Constant(a.out, -1.0);
  d.action_high = advshield::Vec::Constant(a.out, 1.0);
  const MlpPolicy policy(d);
  std::vector<double> obs(static_cast<size_t>(a.in), 0.1), act(static_cast<size_t>(a.out));
  ActContext ctx;
  for (auto _ : state) {
    policy.Act(obs, act, ctx);
    benchmark::DoNotOptimize(act.data());
    obs[0] += 1e-9;
  }
  state.SetLabel(std::to_string(a.in) + "-" + std::to_string(a.hidden) + "-" + std::to_string(a.hidden) + "-" +
                 std::to_string(a.out) + " tanh");
}

void BM_TorchForward(benchmark::State& state) {
  at::set_num_threads(1);
  const Arch a = kArchs[state.range(0)];
  auto net = MakeNet(a);
  torch::NoGradGuard no_grad;
  torch::Tensor x = torch::full({1, a.in}, 0.1f);
  for (auto _ : state) {
    // Same work as Act: tensor from the observation, forward, tanh squash, read back.
    torch::Tensor y = torch::tanh(net->forward(x));
    benchmark::DoNotOptimize(y.data_ptr<float>()[0]);
  }
  state.SetLabel(std::to_string(a.in) + "-" + std::to_string(a.hidden) + "-" + std::to_string(a.hidden) + "-" +
                 std::to_string(a.out) + " tanh");
}

void BM_EigenBatch256(benchmark::State& state) {
  const Arch a = kArchs[state.range(0)];
  auto net = MakeNet(a);
  MlpPolicyData d;
  advshield::learn::ExportMlp(*net, d);
  d.squash = OutputSquash::kNone;
  const MlpPolicy policy(d);
  const advshield::Mat obs = advshield::Mat::Constant(a.in, 256, 0.1);
  advshield::Mat act;
  ActContext ctx;
  const std::vector<ActContext*> contexts(256, &ctx);
  for (auto _ : state) {
    policy.ActBatch(obs, act, contexts);
    benchmark::DoNotOptimize(act.data());
  }
  state.SetItemsProcessed(state.iterations() * 256);
}

void BM_TorchBatch256(benchmark::State& state) {
  at::set_num_threads(1);
  const Arch a = kArchs[state.range(0)];
  auto net = MakeNet(a);
  torch::NoGradGuard no_grad;
  torch::Tensor x = torch::full({256, a.in}, 0.1f);
  for (auto _ : state) {
    torch::Tensor y = net->forward(x);
    benchmark::DoNotOptimize(y.data_ptr<float>()[0]);
  }
  state.SetItemsProcessed(state.iterations() * 256);
}

}  // namespace

BENCHMARK(BM_EigenAct)->Arg(0)->Arg(1);
BENCHMARK(BM_TorchForward)->Arg(0)->Arg(1);
BENCHMARK(BM_EigenBatch256)->Arg(0)->Arg(1);
BENCHMARK(BM_TorchBatch256)->Arg(0)->Arg(1);
BENCHMARK_MAIN();
