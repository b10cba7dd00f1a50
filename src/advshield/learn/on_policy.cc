// PPO, A2C and TRPO (docs/learning.md): rollouts of n_steps, GAE, clipped-surrogate epochs
// (PPO), one plain gradient step (A2C) or a natural-gradient step under a KL bound (TRPO).
#include <algorithm>

#include "advshield/learn/gae.h"
#include "advshield/learn/trainer.h"
#include "advshield/learn/trpo.h"

namespace advshield::learn::detail {
namespace {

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

}  // namespace

std::unique_ptr<Algorithm> MakeOnPolicy(const std::string& algo, const HyperParams& hp, int n, int m, uint64_t seed) {
  return std::make_unique<OnPolicy>(algo, hp, n, m, seed);
}

}  // namespace advshield::learn::detail
