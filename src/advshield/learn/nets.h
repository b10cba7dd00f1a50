// libtorch networks and the loss/update building blocks of the algorithms, each a small
// function so it can be tested against a hand computation.
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "advshield/policy/mlp_policy.h"

namespace advshield::learn {

/// Fully connected network in -> hidden... -> out with one activation for the hidden layers
/// and an identity output layer. Input [batch, in], output [batch, out], float32.
class MlpImpl : public torch::nn::Module {
 public:
  MlpImpl(int in, std::vector<int> hidden, int out, Activation activation);
  torch::Tensor forward(torch::Tensor x);
  /// The affine layers in order.
  const std::vector<torch::nn::Linear>& Layers() const { return layers_; }
  Activation HiddenActivation() const { return activation_; }

 private:
  std::vector<torch::nn::Linear> layers_;
  Activation activation_;
};
TORCH_MODULE(Mlp);

/// `copies` independent networks of MlpImpl's shape evaluated on the same input as batched
/// matrix products: one operation per layer for all copies (the twin critics of TD3 and SAC).
/// Input [batch, in], output [copies, batch, out], float32. Each copy starts as a
/// torch::nn::Linear stack does: weights and biases uniform in +-1/sqrt(fan_in).
class EnsembleMlpImpl : public torch::nn::Module {
 public:
  EnsembleMlpImpl(int copies, int in, std::vector<int> hidden, int out, Activation activation);
  torch::Tensor forward(const torch::Tensor& x);
  int Copies() const { return copies_; }

 private:
  int copies_;
  std::vector<torch::Tensor> weights_;  ///< [copies, fan_in, fan_out] per layer.
  std::vector<torch::Tensor> biases_;   ///< [copies, 1, fan_out] per layer.
  Activation activation_;
};
TORCH_MODULE(EnsembleMlp);

/// Observation normalisation of every policy and detector file the trainers write:
/// z = clip((o - mean) / sqrt(var + kObsEpsilon), -kObsClip, kObsClip).
inline constexpr double kObsEpsilon = 1e-8;
inline constexpr double kObsClip = 10.0;

/// One intra-op libtorch thread and one OpenBLAS thread: what makes a training run depend on
/// its seed alone.
void UseOneThread();

/// Copies the network's weights into MlpPolicyData's layer fields (weights, biases,
/// activations); `out_rows` > 0 keeps only the first out_rows outputs of the last layer
/// (the mean half of a SAC actor's [mean, log_std] head).
void ExportMlp(const MlpImpl& net, MlpPolicyData& data, int out_rows = -1);
/// The inverse of ExportMlp: copies the layers of `data` into `net`; InputError naming the
/// mismatch (and the hyper-parameter to change) unless every layer's shape and activation agree.
void ImportMlp(const MlpPolicyData& data, MlpImpl& net);
/// InputError unless the warm-start policy `init` fits an env of `obs_dim` / `action_dim`
/// (named `env_name`) and has the normalize_obs of the hyper-parameters (`normalize_obs`).
/// Layer shapes are checked by ImportMlp.
void CheckInitPolicy(const MlpPolicyData& init, int obs_dim, int action_dim, const std::string& env_name,
                     bool normalize_obs);

/// PPO's clipped surrogate loss: -mean(min(r A, clip(r, 1-eps, 1+eps) A)), r = exp(logp - old_logp).
/// All tensors [batch]; returns a scalar.
torch::Tensor PpoClippedLoss(const torch::Tensor& logp, const torch::Tensor& old_logp, const torch::Tensor& adv,
                             double clip_range);
/// Value loss mean((returns - v)^2), with v = old + clamp(values - old, -clip, clip) when
/// clip_range_vf > 0 (rl-baselines3's form); tensors [batch].
torch::Tensor PpoValueLoss(const torch::Tensor& values, const torch::Tensor& old_values, const torch::Tensor& returns,
                           double clip_range_vf);
/// Log density of a diagonal Gaussian, summed over the last dim: [batch, dim] -> [batch].
torch::Tensor GaussianLogProb(const torch::Tensor& x, const torch::Tensor& mean, const torch::Tensor& log_std);
/// SAC temperature loss: -mean(log_alpha * (logp + target_entropy)) with logp detached.
torch::Tensor SacAlphaLoss(const torch::Tensor& log_alpha, const torch::Tensor& logp, double target_entropy);
/// TD3 target policy smoothing in normalised action units:
/// clamp(a + clamp(noise_std * eps, -noise_clip, noise_clip), -1, 1), eps standard normal.
torch::Tensor Td3SmoothedAction(const torch::Tensor& target_action, const torch::Tensor& eps, double noise_std,
                                double noise_clip);
/// Tanh-squashed Gaussian sample u = mean + std * eps, a = tanh(u), and its log density
/// log N(u) - sum log(1 - tanh(u)^2) (stable form). Returns {a, logp[batch]}.
std::pair<torch::Tensor, torch::Tensor> SquashedGaussianSample(const torch::Tensor& mean, const torch::Tensor& log_std,
                                                               const torch::Tensor& eps);

/// Copies a [rows, cols] float buffer (row-major) into a new tensor.
torch::Tensor FromRows(const std::vector<float>& data, int64_t rows, int64_t cols);

}  // namespace advshield::learn
