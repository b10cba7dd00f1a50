// The training loop and the six algorithms (docs/learning.md).
//
// Reproducibility: network initialisation uses torch::manual_seed(seed); every other random
// draw comes from an advshield Rng seeded by a counter (env step, gradient step, rollout
// iteration, episode), so a run restored from a checkpoint continues exactly as if it had
// never stopped, and nothing depends on libtorch's generator state.
#include "advshield/learn/train.h"

#include <dlfcn.h>
#include <link.h>
#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <deque>
#include <filesystem>
#include <fstream>
#include <limits>

#include "advshield/core/error.h"
#include "advshield/core/rng.h"
#include "advshield/io/files.h"
#include "advshield/learn/gae.h"
#include "advshield/learn/imitation.h"
#include "advshield/learn/nets.h"
#include "advshield/learn/replay_buffer.h"
#include "advshield/learn/trpo.h"

namespace advshield::learn {
namespace {

// Independent random streams (second argument of StreamSeed applied to the run seed).
enum Stream : uint64_t { kResetStream = 1, kActionStream = 2, kShuffleStream = 3, kUpdateStream = 4 };

constexpr double kRewardClip = 10.0;
constexpr int kReturnWindow = 10;

using Clock = std::chrono::steady_clock;

torch::Tensor VecTensor(const std::vector<double>& v) {
  return torch::from_blob(const_cast<double*>(v.data()), {static_cast<int64_t>(v.size())}, torch::kFloat64).clone();
}
torch::Tensor EigenTensor(const Vec& v) {
  return torch::from_blob(const_cast<double*>(v.data()), {v.size()}, torch::kFloat64).clone();
}
Vec TensorVec(const torch::Tensor& t) {
  const torch::Tensor c = t.to(torch::kFloat64).contiguous();
  Vec v(c.numel());
  std::memcpy(v.data(), c.data_ptr<double>(), sizeof(double) * static_cast<size_t>(c.numel()));
  return v;
}
std::vector<double> TensorStd(const torch::Tensor& t) {
  const Vec v = TensorVec(t);
  return std::vector<double>(v.data(), v.data() + v.size());
}

/// A freshly read tensor (InputArchive::read into a defined tensor would set_() it in place,
/// keeping the old dtype).
torch::Tensor ReadTensor(torch::serialize::InputArchive& a, const std::string& key) {
  torch::Tensor t;
  a.read(key, t);
  return t;
}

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
void OrthogonalInit(MlpImpl& net, double out_gain) {
  torch::NoGradGuard ng;
  const auto& layers = net.Layers();
  for (size_t k = 0; k < layers.size(); ++k) {
    torch::nn::init::orthogonal_(layers[k]->weight, k + 1 == layers.size() ? out_gain : std::sqrt(2.0));
    layers[k]->bias.zero_();
  }
}

Activation ActOf(const HyperParams& hp) { return ParseActivation(hp.activation, "activation"); }

std::vector<torch::Tensor> Params(std::initializer_list<const torch::nn::Module*> modules) {
  std::vector<torch::Tensor> out;
  for (const auto* m : modules) {
    for (const auto& p : m->parameters()) out.push_back(p);
  }
  return out;
}

torch::Tensor RowsTensor(const std::vector<double>& data, int64_t rows, int64_t cols) {
  return torch::from_blob(const_cast<double*>(data.data()), {rows, cols}, torch::kFloat64).to(torch::kFloat32);
}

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
void SaveOptim(torch::serialize::OutputArchive& root, const std::string& key, const torch::optim::Optimizer& o) {
  torch::serialize::OutputArchive a;
  o.save(a);
  root.write(key, a);
}
void LoadOptim(torch::serialize::InputArchive& root, const std::string& key, torch::optim::Optimizer& o) {
  torch::serialize::InputArchive a;
  root.read(key, a);
  o.load(a);
}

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

// ---- PPO, A2C and TRPO ------------------------------------------------------------------

class OnPolicy final : public Algorithm {
 public:
  OnPolicy(const std::string& algo, const HyperParams& hp, int n, int m, uint64_t seed)
      : ppo_(algo == "ppo"),
        trpo_(algo == "trpo"),
        hp_(hp),
        n_(n),
        m_(m),
        seed_(seed),
        actor_(n, hp.hidden, m, ActOf(hp)),
        critic_(n, hp.hidden, 1, ActOf(hp)) {
    if (hp.ortho_init) {
      OrthogonalInit(*actor_, 0.01);
      OrthogonalInit(*critic_, 1.0);
    }
    log_std_ = torch::full({m}, hp.log_std_init, torch::requires_grad());
    auto params = Params({actor_.get(), critic_.get()});
    params.push_back(log_std_);
    if (trpo_) {  // the actor moves by natural-gradient steps; Adam fits the critic only
      optim_ = std::make_unique<torch::optim::Adam>(critic_->parameters(),
                                                    torch::optim::AdamOptions(hp.learning_rate).eps(hp.optimizer_eps));
    } else if (hp.optimizer == "rmsprop") {
      optim_ = std::make_unique<torch::optim::RMSprop>(
          params, torch::optim::RMSpropOptions(hp.learning_rate).alpha(hp.rms_alpha).eps(hp.optimizer_eps));
    } else {
      optim_ = std::make_unique<torch::optim::Adam>(params,
                                                    torch::optim::AdamOptions(hp.learning_rate).eps(hp.optimizer_eps));
    }
    RefreshFastActor();
  }

  void Iterate(Runner& runner) override {
    const int T = hp_.n_steps;
    obs_.assign(static_cast<size_t>(T) * n_, 0.0);
    next_obs_.assign(static_cast<size_t>(T) * n_, 0.0);
    actions_.assign(static_cast<size_t>(T) * m_, 0.0);
    rewards_.assign(static_cast<size_t>(T), 0.0);
    terminated_.assign(static_cast<size_t>(T), false);
    episode_end_.assign(static_cast<size_t>(T), false);
    std::vector<double> mean(static_cast<size_t>(m_)), action(static_cast<size_t>(m_));
    const std::vector<double> stdev = TensorStd(torch::exp(log_std_.detach()));
    ActContext ctx;
    for (int t = 0; t < T; ++t) {
      runner.ObserveStats();
      std::span<double> o(&obs_[static_cast<size_t>(t) * n_], static_cast<size_t>(n_));
      runner.Normalize(runner.Obs(), o);
      fast_actor_->Act(o, mean, ctx);
      Rng rng(StreamSeed(StreamSeed(seed_, kActionStream), static_cast<uint64_t>(runner.Steps())));
      for (int j = 0; j < m_; ++j) action[j] = mean[j] + stdev[j] * rng.Normal();
      std::copy(action.begin(), action.end(), actions_.begin() + static_cast<ptrdiff_t>(t) * m_);
      const Runner::Transition tr = runner.Step(action);
      runner.Normalize(runner.NextObs(),
                       std::span<double>(&next_obs_[static_cast<size_t>(t) * n_], static_cast<size_t>(n_)));
      rewards_[t] = tr.scaled_reward;
      terminated_[t] = tr.terminated;
      episode_end_[t] = tr.episode_end;
    }
    Update(runner.Steps());
    ++iteration_;
  }

  void Update(int64_t /*steps*/) {
    const int T = hp_.n_steps;
    const torch::Tensor obs = RowsTensor(obs_, T, n_);
    const torch::Tensor next_obs = RowsTensor(next_obs_, T, n_);
    const torch::Tensor actions = RowsTensor(actions_, T, m_);
    torch::Tensor old_logp, old_values;
    std::vector<double> values, next_values;
    {
      torch::NoGradGuard ng;
      old_values = critic_->forward(obs).squeeze(-1);
      values = TensorStd(old_values);
      next_values = TensorStd(critic_->forward(next_obs).squeeze(-1));
      old_logp = GaussianLogProb(actions, actor_->forward(obs), log_std_.expand({T, m_}));
    }
    const GaeResult g = ComputeGae(rewards_, values, next_values, terminated_, episode_end_, hp_.gamma, hp_.gae_lambda);
    const torch::Tensor adv_all = VecTensor(g.advantages).to(torch::kFloat32);
    const torch::Tensor ret_all = VecTensor(g.returns).to(torch::kFloat32);
    if (trpo_) {
      UpdateTrpo(obs, actions, old_logp, adv_all, ret_all);
      return;
    }
    const int batch = ppo_ ? std::min(hp_.batch_size, T) : T;
    const int epochs = ppo_ ? hp_.n_epochs : 1;
    const auto params = optim_->param_groups()[0].params();
    std::vector<int64_t> perm(static_cast<size_t>(T));
    for (int e = 0; e < epochs; ++e) {
      for (int i = 0; i < T; ++i) perm[i] = i;
      if (ppo_) {
        Rng rng(StreamSeed(StreamSeed(seed_, kShuffleStream), static_cast<uint64_t>(iteration_ * 4096 + e)));
        for (int i = T - 1; i > 0; --i) std::swap(perm[i], perm[rng.Below(static_cast<uint64_t>(i + 1))]);
      }
      for (int start = 0; start < T; start += batch) {
        const int len = std::min(batch, T - start);
        const torch::Tensor idx = torch::from_blob(perm.data() + start, {len}, torch::kInt64);
        const torch::Tensor o = obs.index_select(0, idx), a = actions.index_select(0, idx);
        torch::Tensor adv = adv_all.index_select(0, idx);
        if (hp_.normalize_advantage && len > 1) adv = (adv - adv.mean()) / (adv.std() + 1e-8);
        const torch::Tensor logp = GaussianLogProb(a, actor_->forward(o), log_std_.expand({len, m_}));
        const torch::Tensor v = critic_->forward(o).squeeze(-1);
        const torch::Tensor ret = ret_all.index_select(0, idx);
        torch::Tensor policy_loss, value_loss;
        if (ppo_) {
          policy_loss = PpoClippedLoss(logp, old_logp.index_select(0, idx), adv, hp_.clip_range);
          value_loss = PpoValueLoss(v, old_values.index_select(0, idx), ret, hp_.clip_range_vf);
        } else {
          policy_loss = -(adv * logp).mean();
          value_loss = (ret - v).pow(2).mean();
        }
        const torch::Tensor entropy = (log_std_ + 0.5 * std::log(2.0 * M_PI * M_E)).sum();
        const torch::Tensor loss = policy_loss + hp_.vf_coef * value_loss - hp_.ent_coef * entropy;
        optim_->zero_grad();
        loss.backward();
        if (hp_.max_grad_norm > 0.0) torch::nn::utils::clip_grad_norm_(params, hp_.max_grad_norm);
        optim_->step();
        ++grad_steps_;
      }
    }
    RefreshFastActor();
  }

  /// TRPO (sb3-contrib's procedure, docs/learning.md): one natural-gradient step of the actor
  /// and log std on the whole rollout, then n_critic_updates epochs of critic minibatches.
  void UpdateTrpo(const torch::Tensor& obs, const torch::Tensor& actions, const torch::Tensor& old_logp,
                  const torch::Tensor& adv_all, const torch::Tensor& ret_all) {
    const int T = hp_.n_steps;
    torch::Tensor adv = adv_all;
    if (hp_.normalize_advantage && T > 1) adv = (adv - adv.mean()) / (adv.std() + 1e-8);
    torch::Tensor old_mean;
    {
      torch::NoGradGuard ng;
      old_mean = actor_->forward(obs);
    }
    const torch::Tensor old_log_std = log_std_.detach().clone();
    std::vector<torch::Tensor> params = actor_->parameters();
    params.push_back(log_std_);
    const SurrogateAndKl evaluate = [&] {
      const torch::Tensor mean = actor_->forward(obs);
      const torch::Tensor logp = GaussianLogProb(actions, mean, log_std_.expand({T, m_}));
      const torch::Tensor surrogate = (adv * torch::exp(logp - old_logp)).mean();
      return std::make_pair(surrogate, DiagGaussianKl(mean, log_std_, old_mean, old_log_std));
    };
    TrpoStepOptions o;
    o.target_kl = hp_.target_kl;
    o.cg_damping = hp_.cg_damping;
    o.cg_max_steps = hp_.cg_max_steps;
    o.line_search_shrinking_factor = hp_.line_search_shrinking_factor;
    o.line_search_max_iter = hp_.line_search_max_iter;
    TrpoPolicyStep(params, evaluate, o);
    ++grad_steps_;
    const int batch = std::min(hp_.batch_size, T);
    std::vector<int64_t> perm(static_cast<size_t>(T));
    for (int e = 0; e < hp_.n_critic_updates; ++e) {
      for (int i = 0; i < T; ++i) perm[i] = i;
      Rng rng(StreamSeed(StreamSeed(seed_, kShuffleStream), static_cast<uint64_t>(iteration_ * 4096 + e)));
      for (int i = T - 1; i > 0; --i) std::swap(perm[i], perm[rng.Below(static_cast<uint64_t>(i + 1))]);
      for (int start = 0; start < T; start += batch) {
        const int len = std::min(batch, T - start);
        const torch::Tensor idx = torch::from_blob(perm.data() + start, {len}, torch::kInt64);
        const torch::Tensor v = critic_->forward(obs.index_select(0, idx)).squeeze(-1);
        const torch::Tensor loss = (ret_all.index_select(0, idx) - v).pow(2).mean();
        optim_->zero_grad();
        loss.backward();
        optim_->step();
        ++grad_steps_;
      }
    }
    RefreshFastActor();
  }

  int64_t GradientSteps() const override { return grad_steps_; }
  void Save(torch::serialize::OutputArchive& a) const override {
    SaveModule(a, "actor", actor_);
    SaveModule(a, "critic", critic_);
    a.write("log_std", log_std_);
    SaveOptim(a, "optim", *optim_);
    a.write("algo_counts", torch::tensor({iteration_, grad_steps_}, torch::kInt64));
  }
  void Load(torch::serialize::InputArchive& a) override {
    LoadModule(a, "actor", actor_);
    LoadModule(a, "critic", critic_);
    a.read("log_std", log_std_);
    LoadOptim(a, "optim", *optim_);
    torch::Tensor t;
    a.read("algo_counts", t);
    iteration_ = t[0].item<int64_t>();
    grad_steps_ = t[1].item<int64_t>();
    RefreshFastActor();
  }
  void Export(MlpPolicyData& d) const override {
    ExportMlp(*actor_, d);
    d.squash = OutputSquash::kClip;
  }
  void InitActor(const MlpPolicyData& d) override {
    if (d.squash != OutputSquash::kClip) {
      ThrowInput(
          "the initial policy's output squash is '{}', but PPO, A2C and TRPO policies clip; start from a ppo, a2c, "
          "trpo "
          "or bc policy",
          OutputSquashName(d.squash));
    }
    ImportMlp(d, *actor_);
    RefreshFastActor();
  }

 private:
  void RefreshFastActor() {
    MlpPolicyData d;
    ExportMlp(*actor_, d);
    d.squash = OutputSquash::kNone;
    fast_actor_ = std::make_unique<MlpPolicy>(std::move(d));
  }

  bool ppo_, trpo_;
  HyperParams hp_;
  int n_, m_;
  uint64_t seed_;
  Mlp actor_, critic_;
  torch::Tensor log_std_;
  std::unique_ptr<torch::optim::Optimizer> optim_;
  std::unique_ptr<MlpPolicy> fast_actor_;
  int64_t iteration_ = 0, grad_steps_ = 0;
  std::vector<double> obs_, next_obs_, actions_, rewards_;
  std::vector<bool> terminated_, episode_end_;
};

// ---- DDPG, TD3 and SAC ------------------------------------------------------------------

class OffPolicy final : public Algorithm {
 public:
  OffPolicy(const std::string& algo, const HyperParams& hp, int n, int m, uint64_t seed)
      : algo_(algo),
        sac_(algo == "sac"),
        twin_(algo != "ddpg"),
        hp_(hp),
        n_(n),
        m_(m),
        seed_(seed),
        actor_(n, hp.hidden, sac_ ? 2 * m : m, ActOf(hp)),
        actor_t_(n, hp.hidden, sac_ ? 2 * m : m, ActOf(hp)),
        q1_(n + m, hp.hidden, 1, ActOf(hp)),
        q2_(n + m, hp.hidden, 1, ActOf(hp)),
        q1_t_(n + m, hp.hidden, 1, ActOf(hp)),
        q2_t_(n + m, hp.hidden, 1, ActOf(hp)),
        buffer_(n, m, hp.buffer_size) {
    PolyakUpdate(*actor_t_, *actor_, 1.0);
    PolyakUpdate(*q1_t_, *q1_, 1.0);
    PolyakUpdate(*q2_t_, *q2_, 1.0);
    const auto opts = torch::optim::AdamOptions(hp.learning_rate).eps(hp.optimizer_eps);
    actor_opt_ = std::make_unique<torch::optim::Adam>(actor_->parameters(), opts);
    critic_opt_ =
        std::make_unique<torch::optim::Adam>(twin_ ? Params({q1_.get(), q2_.get()}) : q1_->parameters(), opts);
    log_alpha_ = torch::full({1}, std::log(hp.ent_coef_init), torch::requires_grad());
    alpha_opt_ = std::make_unique<torch::optim::Adam>(std::vector<torch::Tensor>{log_alpha_}, opts);
    target_entropy_ = hp.target_entropy != 0.0 ? hp.target_entropy : -static_cast<double>(m);
  }

  void Iterate(Runner& runner) override {
    std::vector<double> action(static_cast<size_t>(m_)), o(static_cast<size_t>(n_));
    Rng rng(StreamSeed(StreamSeed(seed_, kActionStream), static_cast<uint64_t>(runner.Steps())));
    runner.ObserveStats();
    if (runner.Steps() < hp_.learning_starts) {
      for (auto& a : action) a = rng.Uniform(-1.0, 1.0);
    } else {
      runner.Normalize(runner.Obs(), o);
      torch::NoGradGuard ng;
      const torch::Tensor x = RowsTensor(o, 1, n_);
      const torch::Tensor out = actor_->forward(x);
      if (sac_) {
        std::vector<double> eps(static_cast<size_t>(m_));
        for (auto& e : eps) e = rng.Normal();
        auto [a, logp] = SquashedGaussianSample(out.slice(1, 0, m_), LogStd(out), RowsTensor(eps, 1, m_));
        action = TensorStd(a);
      } else {
        const std::vector<double> mean = TensorStd(torch::tanh(out));
        for (int j = 0; j < m_; ++j) action[j] = std::clamp(mean[j] + hp_.action_noise * rng.Normal(), -1.0, 1.0);
      }
    }
    const std::vector<double> obs_raw = runner.Obs();
    const Runner::Transition tr = runner.Step(action);
    buffer_.Add(obs_raw, action, tr.scaled_reward, runner.NextObs(), tr.terminated);
    if (runner.Steps() >= hp_.learning_starts && runner.Steps() % hp_.train_freq == 0) {
      for (int g = 0; g < hp_.gradient_steps; ++g) GradientStep(runner);
    }
  }

  int64_t GradientSteps() const override { return grad_steps_; }

  void Save(torch::serialize::OutputArchive& a) const override {
    SaveModule(a, "actor", actor_);
    SaveModule(a, "actor_target", actor_t_);
    SaveModule(a, "q1", q1_);
    SaveModule(a, "q2", q2_);
    SaveModule(a, "q1_target", q1_t_);
    SaveModule(a, "q2_target", q2_t_);
    a.write("log_alpha", log_alpha_);
    SaveOptim(a, "actor_opt", *actor_opt_);
    SaveOptim(a, "critic_opt", *critic_opt_);
    SaveOptim(a, "alpha_opt", *alpha_opt_);
    a.write("algo_counts", torch::tensor({grad_steps_, buffer_.Position(), buffer_.Size()}, torch::kInt64));
    const int64_t s = buffer_.Size();
    a.write("buf_obs", FromRows(buffer_.Obs(), s, n_));
    a.write("buf_next_obs", FromRows(buffer_.NextObs(), s, n_));
    a.write("buf_actions", FromRows(buffer_.Actions(), s, m_));
    a.write("buf_rewards", FromRows(buffer_.Rewards(), s, 1));
    a.write("buf_terminated", FromRows(buffer_.Terminated(), s, 1));
  }
  void Load(torch::serialize::InputArchive& a) override {
    LoadModule(a, "actor", actor_);
    LoadModule(a, "actor_target", actor_t_);
    LoadModule(a, "q1", q1_);
    LoadModule(a, "q2", q2_);
    LoadModule(a, "q1_target", q1_t_);
    LoadModule(a, "q2_target", q2_t_);
    a.read("log_alpha", log_alpha_);
    LoadOptim(a, "actor_opt", *actor_opt_);
    LoadOptim(a, "critic_opt", *critic_opt_);
    LoadOptim(a, "alpha_opt", *alpha_opt_);
    torch::Tensor t;
    a.read("algo_counts", t);
    grad_steps_ = t[0].item<int64_t>();
    const int64_t pos = t[1].item<int64_t>();
    auto fill = [&](const char* key, std::vector<float>& dst) {
      torch::Tensor b;
      a.read(key, b);
      b = b.contiguous();
      dst.assign(b.data_ptr<float>(), b.data_ptr<float>() + b.numel());
    };
    fill("buf_obs", buffer_.Obs());
    fill("buf_next_obs", buffer_.NextObs());
    fill("buf_actions", buffer_.Actions());
    fill("buf_rewards", buffer_.Rewards());
    fill("buf_terminated", buffer_.Terminated());
    buffer_.SetPosition(pos);
  }
  void Export(MlpPolicyData& d) const override {
    ExportMlp(*actor_, d, sac_ ? m_ : -1);
    d.squash = OutputSquash::kTanh;
  }
  /// The actor (and its target) start from a ddpg, td3 or sac policy; SAC keeps its own
  /// initial log-std head (the file holds the mean head only).
  void InitActor(const MlpPolicyData& d) override {
    if (d.squash != OutputSquash::kTanh) {
      ThrowInput(
          "the initial policy's output squash is '{}', but {} policies squash with tanh; start from a ddpg, td3 or "
          "sac policy",
          OutputSquashName(d.squash), algo_);
    }
    MlpPolicyData full = d;
    if (sac_) {
      MlpPolicyData current;
      ExportMlp(*actor_, current);
      if (d.weights.empty() || current.weights.size() != d.weights.size() || d.weights.back().rows() != m_) {
        ThrowInput(
            "the initial policy has {} layers of output {} but the SAC actor has {} layers; give the same 'hidden' "
            "widths",
            d.weights.size(), d.weights.empty() ? 0 : d.weights.back().rows(), current.weights.size());
      }
      full.weights.back() = current.weights.back();
      full.biases.back() = current.biases.back();
      full.weights.back().topRows(m_) = d.weights.back();
      full.biases.back().head(m_) = d.biases.back();
    }
    ImportMlp(full, *actor_);
    PolyakUpdate(*actor_t_, *actor_, 1.0);
  }

 private:
  torch::Tensor LogStd(const torch::Tensor& out) const { return torch::clamp(out.slice(1, m_, 2 * m_), -20.0, 2.0); }

  torch::Tensor Q(Mlp& q, const torch::Tensor& obs, const torch::Tensor& act) {
    return q->forward(torch::cat({obs, act}, 1));
  }

  void GradientStep(const Runner& runner) {
    Rng rng(StreamSeed(StreamSeed(seed_, kUpdateStream), static_cast<uint64_t>(grad_steps_)));
    const int B = hp_.batch_size;
    const std::vector<int64_t> idx = buffer_.SampleIndices(B, rng);
    std::vector<double> obs(static_cast<size_t>(B) * n_), next(static_cast<size_t>(B) * n_),
        act(static_cast<size_t>(B) * m_), rew(static_cast<size_t>(B)), term(static_cast<size_t>(B));
    std::vector<double> raw(static_cast<size_t>(n_));
    for (int b = 0; b < B; ++b) {
      const size_t i = static_cast<size_t>(idx[b]);
      for (int k = 0; k < n_; ++k) raw[k] = buffer_.Obs()[i * n_ + k];
      runner.Normalize(raw, std::span<double>(&obs[static_cast<size_t>(b) * n_], static_cast<size_t>(n_)));
      for (int k = 0; k < n_; ++k) raw[k] = buffer_.NextObs()[i * n_ + k];
      runner.Normalize(raw, std::span<double>(&next[static_cast<size_t>(b) * n_], static_cast<size_t>(n_)));
      for (int k = 0; k < m_; ++k) act[static_cast<size_t>(b) * m_ + k] = buffer_.Actions()[i * m_ + k];
      rew[b] = buffer_.Rewards()[i];
      term[b] = buffer_.Terminated()[i];
    }
    std::vector<double> eps_next(static_cast<size_t>(B) * m_), eps_now(static_cast<size_t>(B) * m_);
    for (auto& e : eps_next) e = rng.Normal();
    for (auto& e : eps_now) e = rng.Normal();
    const torch::Tensor o = RowsTensor(obs, B, n_), o2 = RowsTensor(next, B, n_), a = RowsTensor(act, B, m_);
    const torch::Tensor r = RowsTensor(rew, B, 1), d = RowsTensor(term, B, 1);
    const torch::Tensor en = RowsTensor(eps_next, B, m_), ec = RowsTensor(eps_now, B, m_);

    double alpha = hp_.ent_coef;
    if (sac_ && hp_.auto_entropy) {
      // The losses below use the temperature from before this step's temperature update, which
      // comes first (rl-baselines3's order), with the current policy's log-probabilities.
      alpha = std::exp(log_alpha_.item<double>());
      torch::Tensor logp;
      {
        torch::NoGradGuard ng;
        const torch::Tensor out = actor_->forward(o);
        logp = SquashedGaussianSample(out.slice(1, 0, m_), LogStd(out), ec).second;
      }
      const torch::Tensor alpha_loss = SacAlphaLoss(log_alpha_, logp, target_entropy_);
      alpha_opt_->zero_grad();
      alpha_loss.backward();
      alpha_opt_->step();
    }

    torch::Tensor y;
    {
      torch::NoGradGuard ng;
      torch::Tensor a2, entropy_term;
      if (sac_) {
        const torch::Tensor out = actor_->forward(o2);
        auto [s, logp2] = SquashedGaussianSample(out.slice(1, 0, m_), LogStd(out), en);
        a2 = s;
        entropy_term = alpha * logp2.unsqueeze(1);
      } else {
        a2 = torch::tanh(actor_t_->forward(o2));
        if (algo_ == "td3") a2 = Td3SmoothedAction(a2, en, hp_.target_policy_noise, hp_.target_noise_clip);
      }
      torch::Tensor qt = Q(q1_t_, o2, a2);
      if (twin_) qt = torch::min(qt, Q(q2_t_, o2, a2));
      if (sac_) qt = qt - entropy_term;
      y = r + hp_.gamma * (1.0 - d) * qt;
    }
    torch::Tensor critic_loss = (Q(q1_, o, a) - y).pow(2).mean();
    if (twin_) critic_loss = critic_loss + (Q(q2_, o, a) - y).pow(2).mean();
    critic_opt_->zero_grad();
    critic_loss.backward();
    critic_opt_->step();
    ++grad_steps_;

    const int delay = algo_ == "td3" ? hp_.policy_delay : 1;
    if (grad_steps_ % delay == 0) {
      torch::Tensor actor_loss;
      if (sac_) {
        const torch::Tensor out = actor_->forward(o);
        auto [an, logp] = SquashedGaussianSample(out.slice(1, 0, m_), LogStd(out), ec);
        const torch::Tensor qn = torch::min(Q(q1_, o, an), Q(q2_, o, an));
        actor_loss = (alpha * logp.unsqueeze(1) - qn).mean();
      } else {
        actor_loss = -Q(q1_, o, torch::tanh(actor_->forward(o))).mean();
      }
      actor_opt_->zero_grad();
      actor_loss.backward();
      actor_opt_->step();
      // Critic gradients from the actor loss are cleared by the next critic zero_grad().
      PolyakUpdate(*q1_t_, *q1_, hp_.tau);
      if (twin_) PolyakUpdate(*q2_t_, *q2_, hp_.tau);
      if (!sac_) PolyakUpdate(*actor_t_, *actor_, hp_.tau);
    }
  }

  std::string algo_;
  bool sac_, twin_;
  HyperParams hp_;
  int n_, m_;
  uint64_t seed_;
  Mlp actor_, actor_t_, q1_, q2_, q1_t_, q2_t_;
  ReplayBuffer buffer_;
  torch::Tensor log_alpha_;
  double target_entropy_ = 0.0;
  std::unique_ptr<torch::optim::Adam> actor_opt_, critic_opt_, alpha_opt_;
  int64_t grad_steps_ = 0;
};

void WriteCurve(const std::string& path, const std::vector<CurvePoint>& curve) {
  std::string out = "steps,episodes,gradient_steps,mean_return,wall_seconds\n";
  for (const auto& p : curve) {
    out +=
        fmt::format("{},{},{},{:.9g},{:.3f}\n", p.steps, p.episodes, p.gradient_steps, p.mean_return, p.wall_seconds);
  }
  WriteFileAtomic(path, out);
}

int AlgoIndex(const std::string& algo) {
  const auto& a = Algorithms();
  return static_cast<int>(std::find(a.begin(), a.end(), algo) - a.begin());
}

}  // namespace

TrainResult Train(const Env& env, const HyperParams& hp, const TrainOptions& opt) {
  const auto& algos = Algorithms();
  if (std::find(algos.begin(), algos.end(), opt.algo) == algos.end()) {
    ThrowInput("unknown algorithm '{}'; use one of: ppo, a2c, trpo, ddpg, td3, sac, bc", opt.algo);
  }
  if (opt.out.empty()) ThrowInput("training needs an output file (--out FILE.policy)");
  if (opt.steps < 1) ThrowInput("--steps {} must be at least 1", opt.steps);
  if (opt.algo == "bc") return CloneTeacher(env, hp, opt);
  if (opt.teacher != nullptr) ThrowInput("a teacher (--teacher) is only for --algo bc, not {}", opt.algo);
  UseOneThread();
  torch::manual_seed(opt.seed);
  const std::string ckpt = opt.checkpoint.empty() ? opt.out + ".ckpt" : opt.checkpoint;
  const std::string curve_path = opt.curve.empty() ? opt.out + ".curve.csv" : opt.curve;
  const bool on_policy = opt.algo == "ppo" || opt.algo == "a2c" || opt.algo == "trpo";
  for (const std::string& f : {opt.out, ckpt, curve_path}) {
    const std::filesystem::path parent = std::filesystem::path(f).parent_path();
    std::error_code ec;
    if (!parent.empty()) std::filesystem::create_directories(parent, ec);
    if (ec) ThrowInput("cannot create directory '{}' for '{}': {}", parent.string(), f, ec.message());
  }

  Runner runner(env, hp, opt.seed);
  const int n = runner.ObsDim(), m = runner.ActionDim();
  std::unique_ptr<Algorithm> algo;
  if (on_policy) {
    algo = std::make_unique<OnPolicy>(opt.algo, hp, n, m, opt.seed);
  } else {
    algo = std::make_unique<OffPolicy>(opt.algo, hp, n, m, opt.seed);
  }
  if (opt.init_policy != nullptr && !opt.resume) {
    const MlpPolicyData& init = *opt.init_policy;
    CheckInitPolicy(init, n, m, env.Spec().name, hp.normalize_obs);
    algo->InitActor(init);
    if (hp.normalize_obs)
      runner.SetObsStats(init.obs_mean, init.obs_var, static_cast<double>(std::max<int64_t>(init.training_steps, 1)));
  }
  const int64_t log_every = hp.log_interval > 0 ? hp.log_interval : (on_policy ? hp.n_steps : 1000);
  const int64_t ckpt_every = hp.checkpoint_interval > 0 ? hp.checkpoint_interval : 10 * log_every;

  TrainResult res;
  double wall_before = 0.0;
  if (opt.resume) {
    if (!std::filesystem::exists(ckpt)) ThrowInput("--resume: checkpoint '{}' does not exist", ckpt);
    torch::serialize::InputArchive a;
    try {
      a.load_from(ckpt);
    } catch (const std::exception&) {
      ThrowInput("cannot read checkpoint '{}' (corrupt or not a checkpoint)", ckpt);
    }
    const torch::Tensor meta = ReadTensor(a, "meta");
    if (meta[0].item<int64_t>() != AlgoIndex(opt.algo) || meta[1].item<int64_t>() != static_cast<int64_t>(opt.seed) ||
        meta[2].item<int64_t>() != n || meta[3].item<int64_t>() != m) {
      ThrowInput(
          "checkpoint '{}' was written by --algo {} --seed {} on an env with {} obs / {} actions; resume with the same "
          "settings",
          ckpt, algos[static_cast<size_t>(meta[0].item<int64_t>())], meta[1].item<int64_t>(), meta[2].item<int64_t>(),
          meta[3].item<int64_t>());
    }
    runner.Load(a);
    algo->Load(a);
    torch::Tensor c = ReadTensor(a, "curve");
    for (int64_t i = 0; i < c.size(0); ++i) {
      CurvePoint p;
      p.steps = static_cast<int64_t>(c[i][0].item<double>());
      p.episodes = static_cast<int64_t>(c[i][1].item<double>());
      p.gradient_steps = static_cast<int64_t>(c[i][2].item<double>());
      p.mean_return = c[i][3].item<double>();
      p.wall_seconds = c[i][4].item<double>();
      res.curve.push_back(p);
    }
    wall_before = ReadTensor(a, "wall").item<double>();
  }

  res.start_steps = runner.Steps();
  res.start_gradient_steps = algo->GradientSteps();
  const auto t0 = Clock::now();
  auto wall = [&] { return wall_before + std::chrono::duration<double>(Clock::now() - t0).count(); };
  auto make_policy = [&] {
    MlpPolicyData d;
    algo->Export(d);
    d.normalize_obs = hp.normalize_obs;
    d.obs_mean = runner.ObsStats().mean;
    d.obs_var = runner.ObsStats().var;
    d.obs_epsilon = kObsEpsilon;
    d.obs_clip = kObsClip;
    d.action_low = runner.ActionMid() - runner.ActionHalf();
    d.action_high = runner.ActionMid() + runner.ActionHalf();
    d.env = env.Spec().name;
    d.algorithm = opt.algo;
    d.seed = opt.seed;
    d.training_steps = runner.Steps();
    return d;
  };
  int checkpoints = 0;
  auto checkpoint = [&] {
    torch::serialize::OutputArchive a;
    a.write("meta", torch::tensor({static_cast<int64_t>(AlgoIndex(opt.algo)), static_cast<int64_t>(opt.seed),
                                   static_cast<int64_t>(n), static_cast<int64_t>(m)},
                                  torch::kInt64));
    runner.Save(a);
    algo->Save(a);
    torch::Tensor c = torch::zeros({static_cast<int64_t>(res.curve.size()), 5}, torch::kFloat64);
    for (size_t i = 0; i < res.curve.size(); ++i) {
      const auto& p = res.curve[i];
      const int64_t r = static_cast<int64_t>(i);
      c[r][0] = static_cast<double>(p.steps);
      c[r][1] = static_cast<double>(p.episodes);
      c[r][2] = static_cast<double>(p.gradient_steps);
      c[r][3] = p.mean_return;
      c[r][4] = p.wall_seconds;
    }
    a.write("curve", c);
    a.write("wall", torch::tensor(wall(), torch::kFloat64));
    const std::string tmp = ckpt + ".tmp";
    a.save_to(tmp);
    std::filesystem::rename(tmp, ckpt);
    SaveMlpPolicy(opt.out, make_policy());
    ++checkpoints;
    if (opt.abort_after_checkpoints > 0 && checkpoints >= opt.abort_after_checkpoints) std::_Exit(3);
  };

  int64_t next_log = (runner.Steps() / log_every + 1) * log_every;
  int64_t next_ckpt = (runner.Steps() / ckpt_every + 1) * ckpt_every;
  while (runner.Steps() < opt.steps) {
    algo->Iterate(runner);
    const bool done = runner.Steps() >= opt.steps;
    if (runner.Steps() >= next_log || done) {
      CurvePoint p{runner.Steps(), runner.Episodes(), runner.MeanRecentReturn(), wall(), algo->GradientSteps()};
      res.curve.push_back(p);
      WriteCurve(curve_path, res.curve);
      if (opt.on_log) opt.on_log(p);
      while (next_log <= runner.Steps()) next_log += log_every;
    }
    if (runner.Steps() >= next_ckpt || done) {
      checkpoint();
      while (next_ckpt <= runner.Steps()) next_ckpt += ckpt_every;
    }
  }
  res.policy = make_policy();
  res.steps = runner.Steps();
  res.episodes = runner.Episodes();
  res.gradient_steps = algo->GradientSteps();
  res.wall_seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return res;
}

std::string LoadedBlas() {
  std::string found = "unknown";
  dl_iterate_phdr(
      [](struct dl_phdr_info* info, size_t, void* data) {
        auto* out = static_cast<std::string*>(data);
        const std::string name = info->dlpi_name ? info->dlpi_name : "";
        if (name.find("openblas") != std::string::npos) {
          *out = "openblas";
        } else if (name.find("libblas.so") != std::string::npos && *out != "openblas") {
          std::error_code ec;
          const std::string real = std::filesystem::canonical(name, ec).string();
          *out = real.find("openblas") != std::string::npos ? "openblas" : "reference";
        }
        return 0;
      },
      &found);
  return found;
}

}  // namespace advshield::learn
