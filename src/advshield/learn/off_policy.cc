// DDPG, TD3 and SAC (docs/learning.md): a replay buffer, target networks with Polyak
// averaging, and for SAC the automatic entropy temperature.
#include <algorithm>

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

}  // namespace

std::unique_ptr<Algorithm> MakeOffPolicy(const std::string& algo, const HyperParams& hp, int n, int m, uint64_t seed) {
  return std::make_unique<OffPolicy>(algo, hp, n, m, seed);
}

}  // namespace advshield::learn::detail
