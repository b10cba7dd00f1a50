// The trainers' shared parts (docs/learning.md): the runner that steps the env and keeps the
// episode bookkeeping and normalisation, the algorithm interface, tensor and archive helpers.
// Internal to learn/: train.cc drives an Algorithm made by MakeOnPolicy (on_policy.cc: PPO,
// A2C, TRPO) or MakeOffPolicy (off_policy.cc: DDPG, TD3, SAC).
#pragma once

#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "advshield/core/error.h"
#include "advshield/core/rng.h"
#include "advshield/learn/gae.h"
#include "advshield/learn/nets.h"
#include "advshield/learn/train.h"

namespace advshield::learn::detail {

// Independent random streams (second argument of StreamSeed applied to the run seed).
enum Stream : uint64_t { kResetStream = 1, kActionStream = 2, kShuffleStream = 3, kUpdateStream = 4 };

inline constexpr double kRewardClip = 10.0;
inline constexpr int kReturnWindow = 10;

using Clock = std::chrono::steady_clock;

torch::Tensor VecTensor(const std::vector<double>& v);
torch::Tensor EigenTensor(const Vec& v);
Vec TensorVec(const torch::Tensor& t);
std::vector<double> TensorStd(const torch::Tensor& t);
/// A freshly read tensor (InputArchive::read into a defined tensor would set_() it in place,
/// keeping the old dtype).
torch::Tensor ReadTensor(torch::serialize::InputArchive& a, const std::string& key);

/// Env interaction, episode bookkeeping and normalisation shared by every algorithm.
class Runner {
 public:
  Runner(const Env& prototype, const HyperParams& hp, uint64_t seed)
      : env_(prototype.Clone()), hp_(hp), seed_(seed), obs_rms_(prototype.Spec().ObsDim()), ret_rms_(1) {
    const EnvSpec& s = env_->Spec();
    n_ = s.ObsDim();
    m_ = s.ActionDim();
    horizon_ = s.horizon > 0 ? s.horizon : std::numeric_limits<int>::max();
    for (int j = 0; j < m_; ++j) {
      if (!std::isfinite(s.action_bounds.low[j]) || !std::isfinite(s.action_bounds.high[j])) {
        ThrowInput("training needs finite action bounds, but action {} of env '{}' is unbounded", s.action_names[j],
                   s.name);
      }
    }
    mid_ = 0.5 * (s.action_bounds.high + s.action_bounds.low);
    half_ = 0.5 * (s.action_bounds.high - s.action_bounds.low);
    obs_.resize(static_cast<size_t>(n_));
    next_obs_.resize(static_cast<size_t>(n_));
    env_action_.resize(static_cast<size_t>(m_));
    env_->Reset(StreamSeed(StreamSeed(seed_, kResetStream), 0));
    env_->Observe(obs_);
  }

  int ObsDim() const { return n_; }
  int ActionDim() const { return m_; }
  const std::vector<double>& Obs() const { return obs_; }

  /// The normalised (if enabled) version of `raw` using the current statistics.
  void Normalize(std::span<const double> raw, std::span<double> out) const {
    for (int i = 0; i < n_; ++i) {
      out[i] = hp_.normalize_obs ? std::clamp((raw[i] - obs_rms_.mean[i]) / std::sqrt(obs_rms_.var[i] + kObsEpsilon),
                                              -kObsClip, kObsClip)
                                 : raw[i];
    }
  }
  /// Updates the observation statistics with the current observation (if enabled).
  void ObserveStats() {
    if (hp_.normalize_obs) obs_rms_.Update(obs_);
  }

  struct Transition {
    double reward = 0.0;         ///< Raw env reward.
    double scaled_reward = 0.0;  ///< Reward after reward normalisation (if enabled).
    bool terminated = false;
    bool episode_end = false;  ///< terminated or truncated at the horizon.
  };

  /// Applies `action` (normalised units in [-1, 1]); fills next_obs (the true next obs,
  /// before any reset) and resets the env at an episode end.
  Transition Step(std::span<const double> action) {
    for (int j = 0; j < m_; ++j) env_action_[j] = mid_[j] + half_[j] * std::clamp(action[j], -1.0, 1.0);
    const StepResult r = env_->Step(env_action_);
    Transition t;
    t.reward = std::isfinite(r.reward) ? r.reward : -1e6;
    t.terminated = r.terminated || r.diverged || !env_->Healthy();
    ++ep_len_;
    ++steps_;
    ep_return_ += t.reward;
    t.episode_end = t.terminated || ep_len_ >= horizon_;
    t.scaled_reward = t.reward;
    if (hp_.normalize_reward) {
      ret_acc_ = ret_acc_ * hp_.gamma + t.reward;
      ret_rms_.Update(std::span<const double>(&ret_acc_, 1));
      t.scaled_reward = std::clamp(t.reward / std::sqrt(ret_rms_.var[0] + kObsEpsilon), -kRewardClip, kRewardClip);
    }
    if (env_->Healthy()) {
      env_->Observe(next_obs_);
    } else {
      next_obs_ = obs_;  // terminal anyway; keep finite numbers
    }
    if (t.episode_end) {
      recent_.push_back(ep_return_);
      if (recent_.size() > kReturnWindow) recent_.pop_front();
      ++episodes_;
      ep_return_ = 0.0;
      ep_len_ = 0;
      ret_acc_ = 0.0;
      env_->Reset(StreamSeed(StreamSeed(seed_, kResetStream), static_cast<uint64_t>(episodes_)));
      env_->Observe(obs_);
    } else {
      obs_ = next_obs_;
    }
    return t;
  }
  const std::vector<double>& NextObs() const { return next_obs_; }

  int64_t Steps() const { return steps_; }
  int64_t Episodes() const { return episodes_; }
  double MeanRecentReturn() const {
    if (recent_.empty()) return std::numeric_limits<double>::quiet_NaN();
    double s = 0.0;
    for (double r : recent_) s += r;
    return s / static_cast<double>(recent_.size());
  }
  const RunningMeanStd& ObsStats() const { return obs_rms_; }
  /// Starting observation statistics (warm start), weighted as `count` observations.
  void SetObsStats(const Vec& mean, const Vec& var, double count) {
    obs_rms_.mean = mean;
    obs_rms_.var = var;
    obs_rms_.count = count;
  }
  const Vec& ActionMid() const { return mid_; }
  const Vec& ActionHalf() const { return half_; }

  void Save(torch::serialize::OutputArchive& a) const {
    SimState st;
    env_->Save(st);
    a.write("runner_env", VecTensor(st.data));
    a.write("runner_counts", torch::tensor({steps_, episodes_, static_cast<int64_t>(ep_len_)}, torch::kInt64));
    a.write("runner_reals", torch::tensor({ep_return_, ret_acc_, obs_rms_.count, ret_rms_.count}, torch::kFloat64));
    a.write("runner_obs_mean", EigenTensor(obs_rms_.mean));
    a.write("runner_obs_var", EigenTensor(obs_rms_.var));
    a.write("runner_ret_mean", EigenTensor(ret_rms_.mean));
    a.write("runner_ret_var", EigenTensor(ret_rms_.var));
    a.write("runner_recent", VecTensor(std::vector<double>(recent_.begin(), recent_.end())));
  }
  void Load(torch::serialize::InputArchive& a) {
    torch::Tensor t = ReadTensor(a, "runner_env");
    SimState st;
    st.data = TensorStd(t);
    env_->Restore(st);
    env_->Observe(obs_);
    t = ReadTensor(a, "runner_counts");
    steps_ = t[0].item<int64_t>();
    episodes_ = t[1].item<int64_t>();
    ep_len_ = static_cast<int>(t[2].item<int64_t>());
    t = ReadTensor(a, "runner_reals");
    ep_return_ = t[0].item<double>();
    ret_acc_ = t[1].item<double>();
    obs_rms_.count = t[2].item<double>();
    ret_rms_.count = t[3].item<double>();
    t = ReadTensor(a, "runner_obs_mean");
    obs_rms_.mean = TensorVec(t);
    t = ReadTensor(a, "runner_obs_var");
    obs_rms_.var = TensorVec(t);
    t = ReadTensor(a, "runner_ret_mean");
    ret_rms_.mean = TensorVec(t);
    t = ReadTensor(a, "runner_ret_var");
    ret_rms_.var = TensorVec(t);
    t = ReadTensor(a, "runner_recent");
    const auto r = TensorStd(t);
    recent_.assign(r.begin(), r.end());
  }

 private:
  std::unique_ptr<Env> env_;
  HyperParams hp_;
  uint64_t seed_;
  int n_ = 0, m_ = 0, horizon_ = 0;
  Vec mid_, half_;
  std::vector<double> obs_, next_obs_, env_action_;
  RunningMeanStd obs_rms_, ret_rms_;
  double ret_acc_ = 0.0, ep_return_ = 0.0;
  int ep_len_ = 0;
  int64_t steps_ = 0, episodes_ = 0;
  std::deque<double> recent_;
};

/// rl-baselines3's on-policy initialisation: orthogonal weights with gain sqrt(2) in the
/// hidden layers and `out_gain` in the last one, zero biases.
void OrthogonalInit(MlpImpl& net, double out_gain);
Activation ActOf(const HyperParams& hp);
std::vector<torch::Tensor> Params(std::initializer_list<const torch::nn::Module*> modules);
torch::Tensor RowsTensor(const std::vector<double>& data, int64_t rows, int64_t cols);
template <typename M>
void SaveModule(torch::serialize::OutputArchive& root, const std::string& key, const M& module) {
  torch::serialize::OutputArchive a;
  module->save(a);
  root.write(key, a);
}
template <typename M>
void LoadModule(torch::serialize::InputArchive& root, const std::string& key, M& module) {
  torch::serialize::InputArchive a;
  root.read(key, a);
  module->load(a);
}
void SaveOptim(torch::serialize::OutputArchive& root, const std::string& key, const torch::optim::Optimizer& o);
void LoadOptim(torch::serialize::InputArchive& root, const std::string& key, torch::optim::Optimizer& o);

/// One algorithm: advances the runner by at least one env step per Iterate().
class Algorithm {
 public:
  virtual ~Algorithm() = default;
  virtual void Iterate(Runner& runner) = 0;
  virtual int64_t GradientSteps() const = 0;
  virtual void Save(torch::serialize::OutputArchive& a) const = 0;
  virtual void Load(torch::serialize::InputArchive& a) = 0;
  /// Fills the network fields and output squash of the deployable policy.
  virtual void Export(MlpPolicyData& d) const = 0;
  /// Starts the actor from `d` (TrainOptions::init_policy); InputError if it does not fit.
  virtual void InitActor(const MlpPolicyData& d) = 0;
};

/// PPO, A2C or TRPO (`algo`) for n observations and m actions.
std::unique_ptr<Algorithm> MakeOnPolicy(const std::string& algo, const HyperParams& hp, int n, int m, uint64_t seed);
/// DDPG, TD3 or SAC (`algo`) for n observations and m actions.
std::unique_ptr<Algorithm> MakeOffPolicy(const std::string& algo, const HyperParams& hp, int n, int m, uint64_t seed);

}  // namespace advshield::learn::detail
