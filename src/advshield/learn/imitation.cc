#include "advshield/learn/imitation.h"

#include <fmt/format.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>

#include "advshield/core/error.h"
#include "advshield/core/rng.h"
#include "advshield/envs/env.h"
#include "advshield/io/files.h"
#include "advshield/learn/nets.h"

namespace advshield::learn {
namespace {

enum Stream : uint64_t { kResetStream = 1, kNoiseStream = 2, kShuffleStream = 3 };

struct Dataset {
  std::vector<double> obs;     // steps x n, row-major
  std::vector<double> target;  // steps x m, normalised teacher actions
  int64_t steps = 0;
  int64_t episodes = 0;
};

Dataset Collect(const Env& prototype, const Policy& teacher, const HyperParams& hp, int64_t steps, uint64_t seed) {
  const EnvSpec& spec = prototype.Spec();
  const int n = spec.ObsDim(), m = spec.ActionDim();
  if (teacher.ObsDim() != n || teacher.ActionDim() != m) {
    ThrowInput("the teacher '{}' has {} obs / {} actions but env '{}' has {} / {}", teacher.Describe(), teacher.ObsDim(),
               teacher.ActionDim(), spec.name, n, m);
  }
  const Vec mid = 0.5 * (spec.action_bounds.high + spec.action_bounds.low);
  const Vec half = 0.5 * (spec.action_bounds.high - spec.action_bounds.low);
  for (int j = 0; j < m; ++j) {
    if (!std::isfinite(half[j]) || !(half[j] > 0.0)) {
      ThrowInput("behaviour cloning needs finite action bounds, but action {} of env '{}' is unbounded",
                 spec.action_names[j], spec.name);
    }
  }
  const int horizon = spec.horizon > 0 ? spec.horizon : std::numeric_limits<int>::max();
  std::unique_ptr<Env> env = prototype.Clone();
  Dataset d;
  d.obs.reserve(static_cast<size_t>(steps * n));
  d.target.reserve(static_cast<size_t>(steps * m));
  std::vector<double> obs(static_cast<size_t>(n)), clean(static_cast<size_t>(m)), act(static_cast<size_t>(m));
  ActContext ctx;
  while (d.steps < steps) {
    env->Reset(StreamSeed(StreamSeed(seed, kResetStream), static_cast<uint64_t>(d.episodes)));
    Rng noise(StreamSeed(StreamSeed(seed, kNoiseStream), static_cast<uint64_t>(d.episodes)));
    ++d.episodes;
    for (int t = 0; t < horizon && d.steps < steps; ++t) {
      env->Observe(obs);
      teacher.Act(obs, clean, ctx);
      d.obs.insert(d.obs.end(), obs.begin(), obs.end());
      for (int j = 0; j < m; ++j) {
        const double u = std::clamp((clean[j] - mid[j]) / half[j], -1.0, 1.0);
        d.target.push_back(u);
        act[j] = mid[j] + half[j] * std::clamp(u + hp.action_noise * noise.Normal(), -1.0, 1.0);
      }
      ++d.steps;
      const StepResult r = env->Step(act);
      if (r.terminated || r.diverged || !env->Healthy()) break;
    }
  }
  return d;
}

}  // namespace

TrainResult CloneTeacher(const Env& env, const HyperParams& hp, const TrainOptions& opt) {
  if (opt.teacher == nullptr) ThrowInput("behaviour cloning (--algo bc) needs a teacher controller (--teacher POLICY)");
  if (opt.resume) ThrowInput("--resume does not apply to --algo bc (cloning is not checkpointed; rerun it)");
  if (opt.init_policy != nullptr) ThrowInput("--init does not apply to --algo bc (the clone starts from random weights)");
  if (opt.steps < 10) ThrowInput("--steps {} is too few for behaviour cloning; give at least 10 env steps of data", opt.steps);
  UseOneThread();
  torch::manual_seed(opt.seed);
  const auto t0 = std::chrono::steady_clock::now();
  const EnvSpec& spec = env.Spec();
  const int n = spec.ObsDim(), m = spec.ActionDim();
  const Dataset data = Collect(env, *opt.teacher, hp, opt.steps, opt.seed);

  // Normalisation statistics of the data (population variance), as the policy file applies them.
  Vec mean = Vec::Zero(n), var = Vec::Ones(n);
  const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> x(
      data.obs.data(), data.steps, n);
  if (hp.normalize_obs) {
    mean = x.colwise().mean().transpose();
    var = (x.rowwise() - mean.transpose()).array().square().colwise().mean().transpose();
  }
  std::vector<float> z(data.obs.size());
  for (int64_t i = 0; i < data.steps; ++i) {
    for (int j = 0; j < n; ++j) {
      const double v = x(i, j);
      z[static_cast<size_t>(i * n + j)] = static_cast<float>(
          hp.normalize_obs ? std::clamp((v - mean[j]) / std::sqrt(var[j] + kObsEpsilon), -kObsClip, kObsClip) : v);
    }
  }
  std::vector<float> y(data.target.begin(), data.target.end());
  const torch::Tensor inputs = FromRows(z, data.steps, n);
  const torch::Tensor targets = FromRows(y, data.steps, m);

  // Shuffled split: the last 10% validate.
  std::vector<int64_t> order(static_cast<size_t>(data.steps));
  std::iota(order.begin(), order.end(), 0);
  Rng split(StreamSeed(opt.seed, kShuffleStream));
  for (size_t i = order.size() - 1; i > 0; --i) std::swap(order[i], order[split.Below(i + 1)]);
  const int64_t n_val = std::max<int64_t>(1, data.steps / 10);
  const int64_t n_train = data.steps - n_val;
  const torch::Tensor val_idx = torch::from_blob(order.data() + n_train, {n_val}, torch::kInt64).clone();
  const torch::Tensor val_x = inputs.index_select(0, val_idx), val_y = targets.index_select(0, val_idx);
  std::vector<int64_t> train(order.begin(), order.begin() + n_train);

  Mlp net(n, hp.hidden, m, ParseActivation(hp.activation, "activation"));
  torch::optim::Adam optim(net->parameters(), torch::optim::AdamOptions(hp.learning_rate).eps(hp.optimizer_eps));
  const std::string curve_path = opt.curve.empty() ? opt.out + ".curve.csv" : opt.curve;
  std::string curve = "epoch,train_mse,validation_mse\n";
  double best = std::numeric_limits<double>::infinity();
  MlpPolicyData best_data;
  TrainResult res;
  const int64_t batch = std::min<int64_t>(hp.batch_size, n_train);
  for (int epoch = 1; epoch <= hp.n_epochs; ++epoch) {
    Rng shuffle(StreamSeed(StreamSeed(opt.seed, kShuffleStream), static_cast<uint64_t>(epoch)));
    for (size_t i = train.size() - 1; i > 0; --i) std::swap(train[i], train[shuffle.Below(i + 1)]);
    double sum = 0.0;
    for (int64_t start = 0; start < n_train; start += batch) {
      const int64_t len = std::min(batch, n_train - start);
      const torch::Tensor idx = torch::from_blob(train.data() + start, {len}, torch::kInt64);
      const torch::Tensor loss = (net->forward(inputs.index_select(0, idx)) - targets.index_select(0, idx)).pow(2).mean();
      optim.zero_grad();
      loss.backward();
      optim.step();
      sum += loss.item<double>() * static_cast<double>(len);
      ++res.gradient_steps;
    }
    double val = 0.0;
    {
      torch::NoGradGuard ng;
      val = (net->forward(val_x) - val_y).pow(2).mean().item<double>();
    }
    curve += fmt::format("{},{:.9g},{:.9g}\n", epoch, sum / static_cast<double>(n_train), val);
    if (val < best) {
      best = val;
      ExportMlp(*net, best_data);
    }
  }
  MlpPolicyData& d = best_data;
  d.squash = OutputSquash::kClip;
  d.normalize_obs = hp.normalize_obs;
  d.obs_mean = mean;
  d.obs_var = var;
  d.obs_epsilon = kObsEpsilon;
  d.obs_clip = kObsClip;
  d.action_low = spec.action_bounds.low;
  d.action_high = spec.action_bounds.high;
  d.env = spec.name;
  d.algorithm = "bc";
  d.seed = opt.seed;
  d.training_steps = data.steps;
  SaveMlpPolicy(opt.out, d);
  WriteFileAtomic(curve_path, curve);
  res.policy = d;
  res.validation_mse = best;
  res.steps = data.steps;
  res.episodes = data.episodes;
  res.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace advshield::learn
