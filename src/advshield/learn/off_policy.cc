// DDPG, TD3 and SAC (docs/learning.md): a replay buffer, target networks with Polyak
// averaging, and for SAC the automatic entropy temperature.
#include <algorithm>
#include <tuple>

#include "advshield/learn/flat_params.h"
#include "advshield/learn/replay_buffer.h"
#include "advshield/learn/trainer.h"

namespace advshield::learn::detail {
namespace {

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
        critics_(twin_ ? 2 : 1, n + m, hp.hidden, 1, ActOf(hp)),
        critics_t_(twin_ ? 2 : 1, n + m, hp.hidden, 1, ActOf(hp)),
        buffer_(n, m, hp.buffer_size),
        log_alpha_(torch::full({1}, std::log(hp.ent_coef_init), torch::requires_grad())),
        actor_flat_(actor_->parameters()),
        actor_t_flat_(actor_t_->parameters()),
        critic_flat_(critics_->parameters()),
        critic_t_flat_(critics_t_->parameters()),
        alpha_flat_({log_alpha_}),
        actor_adam_(actor_flat_, hp.learning_rate, hp.optimizer_eps),
        critic_adam_(critic_flat_, hp.learning_rate, hp.optimizer_eps),
        alpha_adam_(alpha_flat_, hp.learning_rate, hp.optimizer_eps) {
    PolyakUpdate(actor_t_flat_, actor_flat_, 1.0);
    PolyakUpdate(critic_t_flat_, critic_flat_, 1.0);
    target_entropy_ = hp.target_entropy != 0.0 ? hp.target_entropy : -static_cast<double>(m);
    // GradientStep fills these in place at every step. The observations are a view of the
    // first n columns of the joint (observation, action) rows the critics read.
    const int64_t b = hp.batch_size;
    batch_obs_act_ = torch::empty({b, n + m}, torch::kFloat32);
    batch_obs_ = batch_obs_act_.narrow(1, 0, n);
    batch_next_ = torch::empty({b, n}, torch::kFloat32);
    batch_rew_ = torch::empty({b, 1}, torch::kFloat32);
    batch_term_ = torch::empty({b, 1}, torch::kFloat32);
    eps_next_ = torch::empty({b, m}, torch::kFloat32);
    eps_now_ = torch::empty({b, m}, torch::kFloat32);
    raw_.resize(static_cast<size_t>(n));
    normalized_.resize(static_cast<size_t>(n));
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
        // SquashedGaussianSample's action, without the log-probability that acting does not need.
        action = TensorStd(torch::tanh(out.slice(1, 0, m_) + torch::exp(LogStd(out)) * RowsTensor(eps, 1, m_)));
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
    SaveModule(a, "critics", critics_);
    SaveModule(a, "critics_target", critics_t_);
    a.write("log_alpha", log_alpha_);
    actor_adam_.Save(a, "actor_adam");
    critic_adam_.Save(a, "critic_adam");
    alpha_adam_.Save(a, "alpha_adam");
    a.write("algo_counts", torch::tensor({grad_steps_, buffer_.Position(), buffer_.Size()}, torch::kInt64));
    const int64_t s = buffer_.Size();
    a.write("buf_obs", FromRows(buffer_.Obs(), s, n_));
    a.write("buf_next_obs", FromRows(buffer_.NextObs(), s, n_));
    a.write("buf_actions", FromRows(buffer_.Actions(), s, m_));
    a.write("buf_rewards", FromRows(buffer_.Rewards(), s, 1));
    a.write("buf_terminated", FromRows(buffer_.Terminated(), s, 1));
  }
  void Load(torch::serialize::InputArchive& a) override {
    torch::serialize::InputArchive probe;
    if (!a.try_read("critics", probe)) {
      ThrowInput(
          "the checkpoint has no 'critics' entry: it was written by an older advshield (separate critics, before the "
          "packed optimiser); start the training afresh without --resume");
    }
    LoadModule(a, "actor", actor_);
    LoadModule(a, "actor_target", actor_t_);
    LoadModule(a, "critics", critics_);
    LoadModule(a, "critics_target", critics_t_);
    a.read("log_alpha", log_alpha_);
    // Reading a module re-points its parameters to the archive's tensors: pack them again.
    for (FlatParams* f : {&actor_flat_, &actor_t_flat_, &critic_flat_, &critic_t_flat_, &alpha_flat_}) f->Repack();
    actor_adam_.Load(a, "actor_adam");
    critic_adam_.Load(a, "critic_adam");
    alpha_adam_.Load(a, "alpha_adam");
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
    ImportMlp(full, *actor_);  // in place: the packed parameters stay packed
    PolyakUpdate(actor_t_flat_, actor_flat_, 1.0);
  }

 private:
  torch::Tensor LogStd(const torch::Tensor& out) const { return torch::clamp(out.slice(1, m_, 2 * m_), -20.0, 2.0); }

  /// Every critic's value: [critics, batch, 1].
  static torch::Tensor Q(EnsembleMlp& q, const torch::Tensor& obs, const torch::Tensor& act) {
    return q->forward(torch::cat({obs, act}, 1));
  }
  /// The smallest critic's value (the only one's for DDPG): [batch, 1].
  static torch::Tensor MinQ(EnsembleMlp& q, const torch::Tensor& obs, const torch::Tensor& act) {
    const torch::Tensor all = Q(q, obs, act);
    return q->Copies() == 1 ? all[0] : all.amin(0);
  }

  void GradientStep(const Runner& runner) {
    Rng rng(StreamSeed(StreamSeed(seed_, kUpdateStream), static_cast<uint64_t>(grad_steps_)));
    const int B = hp_.batch_size;
    buffer_.SampleIndices(B, rng, idx_);
    float* next = batch_next_.data_ptr<float>();
    float *rew = batch_rew_.data_ptr<float>(), *term = batch_term_.data_ptr<float>();
    const auto normalize_into = [&](const std::vector<float>& rows, size_t i, float* out) {
      for (int k = 0; k < n_; ++k) raw_[k] = rows[i * n_ + k];
      runner.Normalize(raw_, normalized_);
      for (int k = 0; k < n_; ++k) out[k] = static_cast<float>(normalized_[k]);
    };
    float* obs_act = batch_obs_act_.data_ptr<float>();
    for (int b = 0; b < B; ++b) {
      const size_t i = static_cast<size_t>(idx_[b]);
      float* joint = obs_act + static_cast<size_t>(b) * (n_ + m_);
      normalize_into(buffer_.Obs(), i, joint);
      normalize_into(buffer_.NextObs(), i, next + static_cast<size_t>(b) * n_);
      for (int k = 0; k < m_; ++k) joint[n_ + k] = buffer_.Actions()[i * m_ + k];
      rew[b] = buffer_.Rewards()[i];
      term[b] = buffer_.Terminated()[i];
    }
    for (torch::Tensor* e : {&eps_next_, &eps_now_}) {
      float* p = e->data_ptr<float>();
      for (int64_t j = 0; j < e->numel(); ++j) p[j] = static_cast<float>(rng.Normal());
    }
    const torch::Tensor &o = batch_obs_, &o2 = batch_next_, &r = batch_rew_, &d = batch_term_;
    const torch::Tensor &en = eps_next_, &ec = eps_now_;

    double alpha = hp_.ent_coef;
    // SAC: the current policy's action and log-probability on the batch, with their graph. The
    // temperature update and the actor loss share them: the actor does not change in between.
    torch::Tensor pi_action, pi_logp;
    if (sac_) {
      const torch::Tensor out = actor_->forward(o);
      std::tie(pi_action, pi_logp) = SquashedGaussianSample(out.slice(1, 0, m_), LogStd(out), ec);
    }
    if (sac_ && hp_.auto_entropy) {
      // The losses below use the temperature from before this step's temperature update, which
      // comes first (rl-baselines3's order), with the current policy's log-probabilities.
      alpha = std::exp(log_alpha_.item<double>());
      const torch::Tensor alpha_loss = SacAlphaLoss(log_alpha_, pi_logp, target_entropy_);  // logp detached
      alpha_flat_.ZeroGrad();
      alpha_loss.backward();
      alpha_adam_.Step();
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
      torch::Tensor qt = MinQ(critics_t_, o2, a2);
      if (sac_) qt = qt - entropy_term;
      y = r + hp_.gamma * (1.0 - d) * qt;
    }
    // The sum over the critics of each one's mean squared error.
    const torch::Tensor critic_loss = (critics_->forward(batch_obs_act_) - y).pow(2).mean({1, 2}).sum();
    critic_flat_.ZeroGrad();
    critic_loss.backward();
    critic_adam_.Step();
    ++grad_steps_;

    const int delay = algo_ == "td3" ? hp_.policy_delay : 1;
    if (grad_steps_ % delay == 0) {
      // The actor loss differentiates the critics with respect to their action input only.
      critic_flat_.RequireGrad(false);
      torch::Tensor actor_loss;
      if (sac_) {
        actor_loss = (alpha * pi_logp.unsqueeze(1) - MinQ(critics_, o, pi_action)).mean();
      } else {
        actor_loss = -Q(critics_, o, torch::tanh(actor_->forward(o)))[0].mean();  // DDPG and TD3: the first critic
      }
      actor_flat_.ZeroGrad();
      actor_loss.backward();
      critic_flat_.RequireGrad(true);
      actor_adam_.Step();
      PolyakUpdate(critic_t_flat_, critic_flat_, hp_.tau);
      if (!sac_) PolyakUpdate(actor_t_flat_, actor_flat_, hp_.tau);
    }
  }

  std::string algo_;
  bool sac_, twin_;
  HyperParams hp_;
  int n_, m_;
  uint64_t seed_;
  Mlp actor_, actor_t_;
  EnsembleMlp critics_, critics_t_;  ///< Two critics (TD3, SAC) or one (DDPG), and their targets.
  ReplayBuffer buffer_;
  torch::Tensor log_alpha_;
  // Declared after the modules and log_alpha_, which they pack.
  FlatParams actor_flat_, actor_t_flat_, critic_flat_, critic_t_flat_, alpha_flat_;
  FlatAdam actor_adam_, critic_adam_, alpha_adam_;
  double target_entropy_ = 0.0;
  // GradientStep's batch (batch_size rows; batch_obs_ is a view into batch_obs_act_) and its
  // scratch rows, allocated once.
  torch::Tensor batch_obs_act_, batch_obs_, batch_next_, batch_rew_, batch_term_, eps_next_, eps_now_;
  std::vector<double> raw_, normalized_;
  std::vector<int64_t> idx_;  ///< The batch's buffer rows.
  int64_t grad_steps_ = 0;
};

}  // namespace

std::unique_ptr<Algorithm> MakeOffPolicy(const std::string& algo, const HyperParams& hp, int n, int m, uint64_t seed) {
  return std::make_unique<OffPolicy>(algo, hp, n, m, seed);
}

}  // namespace advshield::learn::detail
