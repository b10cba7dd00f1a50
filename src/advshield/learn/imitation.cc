#include "advshield/learn/imitation.h"

#include <ATen/CPUGeneratorImpl.h>
#include <fmt/format.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <limits>
#include <mutex>
#include <numeric>

#include "advshield/core/error.h"
#include "advshield/core/parallel.h"
#include "advshield/core/rng.h"
#include "advshield/envs/env.h"
#include "advshield/io/files.h"
#include "advshield/io/hdf5.h"
#include "advshield/learn/nets.h"
#include "advshield/policy/mlp_policy.h"

namespace advshield::learn {
namespace {

enum Stream : uint64_t { kResetStream = 1, kNoiseStream = 2, kShuffleStream = 3, kPolicyStream = 4 };

struct Dataset {
  std::vector<double> obs;     // steps x n, row-major
  std::vector<double> target;  // steps x m, normalised teacher actions
  int64_t steps = 0;
  int64_t episodes = 0;
};

void CheckTeacher(const Env& prototype, const Policy& teacher) {
  const EnvSpec& spec = prototype.Spec();
  const int n = spec.ObsDim(), m = spec.ActionDim();
  if (teacher.ObsDim() != n || teacher.ActionDim() != m) {
    ThrowInput("the teacher '{}' has {} obs / {} actions but env '{}' has {} / {}", teacher.Describe(),
               teacher.ObsDim(), teacher.ActionDim(), spec.name, n, m);
  }
  for (int j = 0; j < m; ++j) {
    const double half = 0.5 * (spec.action_bounds.high[j] - spec.action_bounds.low[j]);
    if (!std::isfinite(half) || !(half > 0.0)) {
      ThrowInput("behaviour cloning needs finite action bounds, but action {} of env '{}' is unbounded",
                 spec.action_names[j], spec.name);
    }
  }
}

/// Rounds collect episodes in batches of this many, run in parallel; a fixed number so that
/// the data do not depend on the thread count.
constexpr int kEpisodesPerBatch = 16;

/// The labelled states of one collected episode.
struct EpisodeData {
  std::vector<double> obs, target;  // labels x n and labels x m, row-major
  std::vector<int> label_step;      // the env step of each label
  int steps = 0;                    // env steps taken
};

/// Where and how a round collects: see Collect.
struct Collection {
  const Policy& teacher;
  const Policy& driver;
  const std::function<bool(std::span<const double>, ActContext&)>& label_here;
  bool teacher_acts_when_labelled;
  const HyperParams& hp;
  uint64_t seed;
};

/// Episode `episode` of a round, at most `max_steps` env steps: reset from its own seed,
/// driven by c.driver (or the teacher's label where c.teacher_acts_when_labelled) plus
/// Gaussian noise of std hp.action_noise in normalised units, every state for which
/// c.label_here is true (all when empty) labelled with the teacher's action in normalised
/// units, clipped to [-1, 1]. Its policies draw from the episode's own ActContext stream.
EpisodeData CollectEpisode(const Collection& c, Env& env, uint64_t episode, int max_steps) {
  const EnvSpec& spec = env.Spec();
  const int n = spec.ObsDim(), m = spec.ActionDim();
  const Vec mid = 0.5 * (spec.action_bounds.high + spec.action_bounds.low);
  const Vec half = 0.5 * (spec.action_bounds.high - spec.action_bounds.low);
  std::vector<double> obs(static_cast<size_t>(n)), clean(static_cast<size_t>(m)), act(static_cast<size_t>(m));
  env.Reset(StreamSeed(StreamSeed(c.seed, kResetStream), episode));
  Rng noise(StreamSeed(StreamSeed(c.seed, kNoiseStream), episode));
  ActContext ctx;
  ctx.rng = Rng(StreamSeed(StreamSeed(c.seed, kPolicyStream), episode));
  ctx.plant = &env;
  EpisodeData e;
  for (int t = 0; t < max_steps; ++t) {
    env.Observe(obs);
    ctx.step = t;
    ctx.steps_left = max_steps - t;
    const bool labelled = !c.label_here || c.label_here(obs, ctx);
    if (labelled) {
      c.teacher.Act(obs, clean, ctx);
      e.obs.insert(e.obs.end(), obs.begin(), obs.end());
      for (int j = 0; j < m; ++j) e.target.push_back(std::clamp((clean[j] - mid[j]) / half[j], -1.0, 1.0));
      e.label_step.push_back(t);
    }
    const bool label_is_action = labelled && (&c.driver == &c.teacher || c.teacher_acts_when_labelled);
    if (!label_is_action) c.driver.Act(obs, clean, ctx);
    for (int j = 0; j < m; ++j) {
      const double u = std::clamp((clean[j] - mid[j]) / half[j], -1.0, 1.0);
      act[j] = mid[j] + half[j] * std::clamp(u + c.hp.action_noise * noise.Normal(), -1.0, 1.0);
    }
    ++e.steps;
    const StepResult r = env.Step(act);
    if (r.terminated || r.diverged || !env.Healthy()) break;
  }
  return e;
}

/// Appends `steps` env steps of data to `d`: episodes numbered on from d.episodes, each
/// collected by CollectEpisode, in parallel batches on `threads` workers; the data are those
/// of running the episodes one after another until `steps` env steps (the last one cut
/// there), at any thread count.
void Collect(const Env& prototype, const Collection& c, int64_t steps, int threads, Dataset& d,
             const std::function<void(int64_t)>& on_steps = {}) {
  const EnvSpec& spec = prototype.Spec();
  const int n = spec.ObsDim(), m = spec.ActionDim();
  const int64_t horizon = spec.horizon > 0 ? spec.horizon : std::numeric_limits<int>::max();
  std::vector<std::unique_ptr<Env>> envs(static_cast<size_t>(ResolveThreads(threads)));
  for (auto& e : envs) e = prototype.Clone();
  std::vector<EpisodeData> batch(kEpisodesPerBatch);
  for (int64_t done = 0; done < steps;) {
    const int cap = static_cast<int>(std::min(horizon, steps - done));
    const uint64_t first = static_cast<uint64_t>(d.episodes);
    ParallelFor(kEpisodesPerBatch, threads, [&](int worker, int64_t i) {
      batch[static_cast<size_t>(i)] = CollectEpisode(c, *envs[static_cast<size_t>(worker)], first + i, cap);
    });
    const int64_t before = done;
    for (const EpisodeData& e : batch) {
      if (done >= steps) break;
      ++d.episodes;
      const int64_t keep = std::min<int64_t>(e.steps, steps - done);
      for (size_t k = 0; k < e.label_step.size() && e.label_step[k] < keep; ++k) {
        d.obs.insert(d.obs.end(), e.obs.begin() + static_cast<int64_t>(k) * n,
                     e.obs.begin() + static_cast<int64_t>(k + 1) * n);
        d.target.insert(d.target.end(), e.target.begin() + static_cast<int64_t>(k) * m,
                        e.target.begin() + static_cast<int64_t>(k + 1) * m);
        ++d.steps;
      }
      done += keep;
    }
    if (on_steps) on_steps(done - before);
  }
}

/// InputError unless `init` can start the student: CheckInitPolicy, and a tanh or clip squash.
void CheckInitialStudent(const Env& env, const HyperParams& hp, const MlpPolicyData& init) {
  const EnvSpec& spec = env.Spec();
  CheckInitPolicy(init, spec.ObsDim(), spec.ActionDim(), spec.name, hp.normalize_obs);
  if (init.squash != OutputSquash::kClip && init.squash != OutputSquash::kTanh) {
    ThrowInput(
        "the initial student's output squash is '{}'; a student starts from a policy that squashes with "
        "clip or tanh",
        OutputSquashName(init.squash));
  }
}

/// Fits the student on `data` (hp.hidden / hp.activation network, Adam, hp.n_epochs epochs,
/// mean squared error on 90%, the epoch with the lowest error on the other 10% kept). With
/// opt.init_policy the network starts as that policy (epoch 0, kept when no epoch beats it),
/// with its observation statistics and output squash; otherwise from random weights with the
/// data's statistics and the "clip" squash. The error is taken after a tanh squash; for a
/// clip, on the raw output from random weights and on the clipped output from an initial
/// policy (see `predict`).
MlpPolicyData Fit(const Env& env, const HyperParams& hp, const TrainOptions& opt, const Dataset& data,
                  std::string& curve, TrainResult& res) {
  const EnvSpec& spec = env.Spec();
  const int n = spec.ObsDim(), m = spec.ActionDim();
  if (data.steps < 10) {
    ThrowInput("only {} labelled states were collected; behaviour cloning needs at least 10 (give more --steps)",
               data.steps);
  }
  const MlpPolicyData* init = opt.init_policy;
  // Normalisation statistics of the data (population variance), as the policy file applies them.
  Vec mean = Vec::Zero(n), var = Vec::Ones(n);
  double obs_epsilon = kObsEpsilon, obs_clip = kObsClip;
  const Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> x(data.obs.data(),
                                                                                                   data.steps, n);
  if (init != nullptr) {
    mean = init->obs_mean;
    var = init->obs_var;
    obs_epsilon = init->obs_epsilon;
    obs_clip = init->obs_clip;
  } else if (hp.normalize_obs) {
    mean = x.colwise().mean().transpose();
    var = (x.rowwise() - mean.transpose()).array().square().colwise().mean().transpose();
  }
  std::vector<float> z(data.obs.size());
  for (int64_t i = 0; i < data.steps; ++i) {
    for (int j = 0; j < n; ++j) {
      const double v = x(i, j);
      z[static_cast<size_t>(i * n + j)] = static_cast<float>(
          hp.normalize_obs ? std::clamp((v - mean[j]) / std::sqrt(var[j] + obs_epsilon), -obs_clip, obs_clip) : v);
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
  const OutputSquash squash = init != nullptr ? init->squash : OutputSquash::kClip;
  // The deployed action's error. A network from random weights is fitted on its raw output (its
  // outputs stay near the targets' range, and the clip then changes nothing); an initial
  // policy's raw outputs may lie far outside [-1, 1] where its clip saturates, so there the
  // error is that of the clipped output, with the gradient passed straight through the clip.
  const bool clip_error = init != nullptr && squash == OutputSquash::kClip;
  const auto predict = [&](const torch::Tensor& in) {
    const torch::Tensor out = net->forward(in);
    if (squash == OutputSquash::kTanh) return torch::tanh(out);
    return clip_error ? out + (out.clamp(-1.0, 1.0) - out).detach() : out;
  };
  double best = std::numeric_limits<double>::infinity();
  MlpPolicyData best_data;
  const auto keep_if_best = [&](int epoch, double train_mse) {
    double val = 0.0;
    {
      torch::NoGradGuard ng;
      val = (predict(val_x) - val_y).pow(2).mean().item<double>();
    }
    curve += fmt::format("{},{:.9g},{:.9g}\n", epoch, train_mse, val);
    if (val < best) {
      best = val;
      ExportMlp(*net, best_data);
    }
  };
  if (init != nullptr) {
    ImportMlp(*init, *net);
    const torch::Tensor train_idx = torch::from_blob(train.data(), {n_train}, torch::kInt64);
    torch::NoGradGuard ng;
    keep_if_best(
        0,
        (predict(inputs.index_select(0, train_idx)) - targets.index_select(0, train_idx)).pow(2).mean().item<double>());
  }
  torch::optim::Adam optim(net->parameters(), torch::optim::AdamOptions(hp.learning_rate).eps(hp.optimizer_eps));
  const int64_t batch = std::min<int64_t>(hp.batch_size, n_train);
  for (int epoch = 1; epoch <= hp.n_epochs; ++epoch) {
    Rng shuffle(StreamSeed(StreamSeed(opt.seed, kShuffleStream), static_cast<uint64_t>(epoch)));
    for (size_t i = train.size() - 1; i > 0; --i) std::swap(train[i], train[shuffle.Below(i + 1)]);
    double sum = 0.0;
    for (int64_t start = 0; start < n_train; start += batch) {
      const int64_t len = std::min(batch, n_train - start);
      const torch::Tensor idx = torch::from_blob(train.data() + start, {len}, torch::kInt64);
      const torch::Tensor loss = (predict(inputs.index_select(0, idx)) - targets.index_select(0, idx)).pow(2).mean();
      optim.zero_grad();
      loss.backward();
      optim.step();
      sum += loss.item<double>() * static_cast<double>(len);
      ++res.gradient_steps;
    }
    keep_if_best(epoch, sum / static_cast<double>(n_train));
  }
  MlpPolicyData& d = best_data;
  d.squash = squash;
  d.normalize_obs = hp.normalize_obs;
  d.obs_mean = mean;
  d.obs_var = var;
  d.obs_epsilon = obs_epsilon;
  d.obs_clip = obs_clip;
  d.action_low = spec.action_bounds.low;
  d.action_high = spec.action_bounds.high;
  d.env = spec.name;
  d.seed = opt.seed;
  d.training_steps = data.steps;
  res.validation_mse = best;
  return best_data;
}

}  // namespace

TrainResult CloneTeacher(const Env& env, const HyperParams& hp, const TrainOptions& opt) {
  if (opt.teacher == nullptr) ThrowInput("behaviour cloning (--algo bc) needs a teacher controller (--teacher POLICY)");
  if (opt.resume) ThrowInput("--resume does not apply to --algo bc (cloning is not checkpointed; rerun it)");
  if (opt.init_policy != nullptr)
    ThrowInput("--init does not apply to --algo bc (the clone starts from random weights)");
  if (opt.steps < 10)
    ThrowInput("--steps {} is too few for behaviour cloning; give at least 10 env steps of data", opt.steps);
  CheckTeacher(env, *opt.teacher);
  UseOneThread();
  torch::manual_seed(opt.seed);
  const auto t0 = std::chrono::steady_clock::now();
  Dataset data;
  const std::function<bool(std::span<const double>, ActContext&)> label_all;
  Collect(env, {*opt.teacher, *opt.teacher, label_all, false, hp, opt.seed}, opt.steps, 1, data);
  TrainResult res;
  std::string curve = "epoch,train_mse,validation_mse\n";
  res.policy = Fit(env, hp, opt, data, curve, res);
  res.policy.algorithm = "bc";
  SaveMlpPolicy(opt.out, res.policy);
  WriteFileAtomic(opt.curve.empty() ? opt.out + ".curve.csv" : opt.curve, curve);
  res.steps = data.steps;
  res.episodes = data.episodes;
  res.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

namespace {

/// DAgger's state after a finished round (docs/fallbacks.md "Resuming DAgger"): the labels so
/// far, the curve, the counters and torch's generator; the round's student is the policy file
/// next to it, named by the round.
struct DaggerCheckpoint {
  int rounds_done = 0;
  Dataset data;
  std::string curve;
  int64_t gradient_steps = 0;
  std::vector<uint8_t> torch_rng;
};

constexpr const char* kDaggerFormat = "advshield.dagger-checkpoint";

std::string StudentPath(const std::string& checkpoint, int round) {
  return fmt::format("{}.round{}.policy", checkpoint, round);
}

void SaveDaggerCheckpoint(const std::string& path, const DaggerCheckpoint& c, int n, int m) {
  h5::WriteFileAtomic(path, [&](const h5::Node& f) {
    f.SetAttr("format", std::string(kDaggerFormat));
    f.SetAttr("rounds_done", static_cast<int64_t>(c.rounds_done));
    f.SetAttr("steps", c.data.steps);
    f.SetAttr("episodes", c.data.episodes);
    f.SetAttr("gradient_steps", c.gradient_steps);
    // A dataset, not an attribute: HDF5's default attributes hold at most 64 KiB, less than
    // the curve of many rounds of hundreds of epochs.
    f.Write("curve", std::vector<uint8_t>(c.curve.begin(), c.curve.end()), {static_cast<uint64_t>(c.curve.size())});
    const auto rows = static_cast<uint64_t>(c.data.steps);
    f.Write("obs", c.data.obs, {rows, static_cast<uint64_t>(n)});
    f.Write("target", c.data.target, {rows, static_cast<uint64_t>(m)});
    f.Write("torch_rng", c.torch_rng, {static_cast<uint64_t>(c.torch_rng.size())});
  });
}

DaggerCheckpoint LoadDaggerCheckpoint(const std::string& path, int n, int m) {
  const h5::Node f = h5::OpenFile(path);
  if (f.GetString("format") != kDaggerFormat)
    ThrowInput("{} is not a DAgger checkpoint; delete it to start over", path);
  DaggerCheckpoint c;
  c.rounds_done = static_cast<int>(f.GetInt("rounds_done"));
  c.data.steps = f.GetInt("steps");
  c.data.episodes = f.GetInt("episodes");
  c.gradient_steps = f.GetInt("gradient_steps");
  if (f.Has("curve")) {
    const std::vector<uint8_t> curve = f.ReadBytes("curve");
    c.curve.assign(curve.begin(), curve.end());
  } else {
    c.curve = f.GetString("curve");  // checkpoints written before session 22 keep it as an attribute
  }
  c.data.obs = f.ReadDoubles("obs");
  c.data.target = f.ReadDoubles("target");
  c.torch_rng = f.ReadBytes("torch_rng");
  if (c.data.obs.size() != static_cast<size_t>(c.data.steps * n) ||
      c.data.target.size() != static_cast<size_t>(c.data.steps * m)) {
    ThrowInput("DAgger checkpoint {} holds labels of another env's size; delete it to start over", path);
  }
  return c;
}

std::vector<uint8_t> TorchRngState() {
  const at::Generator& g = at::detail::getDefaultCPUGenerator();
  const at::Tensor state = g.get_state();
  const auto* bytes = state.data_ptr<uint8_t>();
  return {bytes, bytes + state.numel()};
}

void SetTorchRngState(const std::vector<uint8_t>& bytes) {
  at::Tensor state = torch::empty({static_cast<int64_t>(bytes.size())}, torch::kUInt8);
  std::copy(bytes.begin(), bytes.end(), state.data_ptr<uint8_t>());
  at::Generator g = at::detail::getDefaultCPUGenerator();
  const std::lock_guard<std::mutex> lock(g.mutex());
  g.set_state(state);
}

}  // namespace

TrainResult DistillDagger(const Env& env, const HyperParams& hp, const TrainOptions& opt, const DaggerOptions& dagger) {
  if (opt.teacher == nullptr) ThrowInput("DAgger needs a teacher controller (e.g. aux.teacher: mpc)");
  if (dagger.rounds < 1) ThrowInput("DAgger rounds {} must be >= 1", dagger.rounds);
  if (opt.steps < 10) ThrowInput("DAgger steps {} per round are too few; give at least 10", opt.steps);
  CheckTeacher(env, *opt.teacher);
  if (opt.init_policy != nullptr) CheckInitialStudent(env, hp, *opt.init_policy);
  UseOneThread();
  torch::manual_seed(opt.seed);
  const auto t0 = std::chrono::steady_clock::now();
  Dataset data;
  TrainResult res;
  std::string curve = "round,epoch,train_mse,validation_mse,labelled_states\n";
  std::shared_ptr<const Policy> student;
  const int n = env.Spec().ObsDim(), m = env.Spec().ActionDim();
  const std::string checkpoint = opt.checkpoint.empty() ? opt.out + ".ckpt" : opt.checkpoint;
  int first_round = 0;
  if (opt.resume && std::filesystem::exists(checkpoint)) {
    DaggerCheckpoint c = LoadDaggerCheckpoint(checkpoint, n, m);
    if (c.rounds_done >= 1 && c.rounds_done <= dagger.rounds) {
      const MlpPolicyData last = ReadMlpPolicy(StudentPath(checkpoint, c.rounds_done - 1));
      if (last.training_steps != c.data.steps) {
        ThrowInput("DAgger checkpoint {} and its student {} disagree ({} and {} labels); delete both to start over",
                   checkpoint, StudentPath(checkpoint, c.rounds_done - 1), c.data.steps, last.training_steps);
      }
      first_round = c.rounds_done;
      data = std::move(c.data);
      curve = std::move(c.curve);
      res.gradient_steps = c.gradient_steps;
      SetTorchRngState(c.torch_rng);
      res.policy = last;
      student = std::make_shared<MlpPolicy>(res.policy);
      res.start_steps = static_cast<int64_t>(first_round) * opt.steps;
      if (dagger.on_steps) dagger.on_steps(res.start_steps);
    }
  }
  for (int round = first_round; round < dagger.rounds; ++round) {
    const std::shared_ptr<const Policy> driver = dagger.driver ? dagger.driver(student) : nullptr;
    const Policy& drive = driver ? *driver : (student ? *student : *opt.teacher);
    const bool teacher_acts = round == 0 && dagger.teacher_acts_when_labelled_in_round0;
    Collect(
        env,
        {*opt.teacher, drive, dagger.label_here, teacher_acts, hp, StreamSeed(opt.seed, static_cast<uint64_t>(round))},
        opt.steps, dagger.threads, data, dagger.on_steps);
    std::string round_curve;
    res.policy = Fit(env, hp, opt, data, round_curve, res);
    for (size_t a = 0, b; a < round_curve.size(); a = b + 1) {  // prefix each "epoch,train,val" line with the round
      b = round_curve.find('\n', a);
      curve += fmt::format("{},{},{}\n", round, round_curve.substr(a, b - a), data.steps);
    }
    student = std::make_shared<MlpPolicy>(res.policy);
    if (round + 1 < dagger.rounds) {  // the round's student first, then the checkpoint that names it
      SaveMlpPolicy(StudentPath(checkpoint, round), res.policy);
      SaveDaggerCheckpoint(checkpoint, {round + 1, data, curve, res.gradient_steps, TorchRngState()}, n, m);
      if (round > 0) std::filesystem::remove(StudentPath(checkpoint, round - 1));
      if (dagger.on_checkpoint) dagger.on_checkpoint(round + 1);
    }
  }
  res.policy.algorithm = "dagger";
  SaveMlpPolicy(opt.out, res.policy);
  WriteFileAtomic(opt.curve.empty() ? opt.out + ".curve.csv" : opt.curve, curve);
  std::error_code ignored;
  std::filesystem::remove(checkpoint, ignored);
  for (int round = 0; round < dagger.rounds; ++round) std::filesystem::remove(StudentPath(checkpoint, round), ignored);
  res.steps = static_cast<int64_t>(dagger.rounds) * opt.steps;
  res.episodes = data.episodes;
  res.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace advshield::learn
