#include "advshield/learn/nets.h"

#include <cmath>

#include "advshield/core/error.h"

// OpenBLAS's own thread count (libtorch's at::set_num_threads does not reach the pthread
// build); weak so that another BLAS links too.
extern "C" void openblas_set_num_threads(int) __attribute__((weak));

namespace advshield::learn {

void UseOneThread() {
  at::set_num_threads(1);
  if (openblas_set_num_threads != nullptr) openblas_set_num_threads(1);
}

MlpImpl::MlpImpl(int in, std::vector<int> hidden, int out, Activation activation) : activation_(activation) {
  int prev = in;
  hidden.push_back(out);
  for (size_t k = 0; k < hidden.size(); ++k) {
    std::string name = "l";
    name += std::to_string(k);
    layers_.push_back(register_module(name, torch::nn::Linear(prev, hidden[k])));
    prev = hidden[k];
  }
}

torch::Tensor MlpImpl::forward(torch::Tensor x) {
  for (size_t k = 0; k < layers_.size(); ++k) {
    x = layers_[k]->forward(x);
    if (k + 1 < layers_.size()) {
      if (activation_ == Activation::kTanh) {
        x = torch::tanh(x);
      } else if (activation_ == Activation::kRelu) {
        x = torch::relu(x);
      }
    }
  }
  return x;
}

EnsembleMlpImpl::EnsembleMlpImpl(int copies, int in, std::vector<int> hidden, int out, Activation activation)
    : copies_(copies), activation_(activation) {
  ADVSHIELD_CHECK(copies >= 1);
  hidden.push_back(out);
  int prev = in;
  torch::NoGradGuard ng;
  for (size_t k = 0; k < hidden.size(); ++k) {
    const double bound = 1.0 / std::sqrt(static_cast<double>(prev));
    std::string w = "w", b = "b";  // (not "w" + ...: a false -Wrestrict of GCC 12)
    w += std::to_string(k);
    b += std::to_string(k);
    weights_.push_back(register_parameter(w, torch::empty({copies, prev, hidden[k]}).uniform_(-bound, bound)));
    biases_.push_back(register_parameter(b, torch::empty({copies, 1, hidden[k]}).uniform_(-bound, bound)));
    prev = hidden[k];
  }
}

torch::Tensor EnsembleMlpImpl::forward(const torch::Tensor& x) {
  torch::Tensor h = x.unsqueeze(0).expand({copies_, x.size(0), x.size(1)});
  for (size_t k = 0; k < weights_.size(); ++k) {
    h = torch::baddbmm(biases_[k], h, weights_[k]);
    if (k + 1 == weights_.size()) break;
    if (activation_ == Activation::kTanh) {
      h = torch::tanh(h);
    } else if (activation_ == Activation::kRelu) {
      h = torch::relu(h);
    }
  }
  return h;
}

void ExportMlp(const MlpImpl& net, MlpPolicyData& data, int out_rows) {
  torch::NoGradGuard no_grad;
  data.weights.clear();
  data.biases.clear();
  data.activations.clear();
  const auto& layers = net.Layers();
  for (size_t k = 0; k < layers.size(); ++k) {
    torch::Tensor w = layers[k]->weight.detach().to(torch::kFloat32).contiguous();
    torch::Tensor b = layers[k]->bias.detach().to(torch::kFloat32).contiguous();
    if (k + 1 == layers.size() && out_rows > 0) {
      w = w.slice(0, 0, out_rows).contiguous();
      b = b.slice(0, 0, out_rows).contiguous();
    }
    const int64_t rows = w.size(0), cols = w.size(1);
    using RowMatF = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    data.weights.push_back(Eigen::Map<const RowMatF>(w.data_ptr<float>(), rows, cols));
    data.biases.push_back(Eigen::Map<const VecF>(b.data_ptr<float>(), rows));
    data.activations.push_back(k + 1 < layers.size() ? net.HiddenActivation() : Activation::kIdentity);
  }
}

void CheckInitPolicy(const MlpPolicyData& init, int obs_dim, int action_dim, const std::string& env_name,
                     bool normalize_obs) {
  if (init.ObsDim() != obs_dim || init.ActionDim() != action_dim) {
    ThrowInput("the initial policy has {} obs / {} actions but env '{}' has {} / {}", init.ObsDim(), init.ActionDim(),
               env_name, obs_dim, action_dim);
  }
  if (init.normalize_obs != normalize_obs) {
    ThrowInput("the initial policy {} its observations but normalize_obs is {}; set normalize_obs: {}",
               init.normalize_obs ? "normalises" : "does not normalise", normalize_obs ? "true" : "false",
               init.normalize_obs ? "true" : "false");
  }
}

void ImportMlp(const MlpPolicyData& d, MlpImpl& net) {
  const auto& layers = net.Layers();
  if (d.weights.size() != layers.size()) {
    ThrowInput("the initial policy has {} layers but the network has {}; give the same 'hidden' widths",
               d.weights.size(), layers.size());
  }
  torch::NoGradGuard ng;
  using RowMatF = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  for (size_t k = 0; k < layers.size(); ++k) {
    const auto& w = layers[k]->weight;
    if (d.weights[k].rows() != w.size(0) || d.weights[k].cols() != w.size(1)) {
      ThrowInput(
          "layer {} of the initial policy is {} x {} but the network's is {} x {}; give the same 'hidden' widths", k,
          d.weights[k].rows(), d.weights[k].cols(), w.size(0), w.size(1));
    }
    const Activation want = k + 1 < layers.size() ? net.HiddenActivation() : Activation::kIdentity;
    if (d.activations[k] != want) {
      ThrowInput("layer {} of the initial policy uses {} but the network uses {}; give the same 'activation'", k,
                 ActivationName(d.activations[k]), ActivationName(want));
    }
    const RowMatF rw = d.weights[k];
    w.copy_(torch::from_blob(const_cast<float*>(rw.data()), {rw.rows(), rw.cols()}, torch::kFloat32));
    layers[k]->bias.copy_(
        torch::from_blob(const_cast<float*>(d.biases[k].data()), {d.biases[k].size()}, torch::kFloat32));
  }
}

torch::Tensor PpoClippedLoss(const torch::Tensor& logp, const torch::Tensor& old_logp, const torch::Tensor& adv,
                             double clip_range) {
  const torch::Tensor ratio = torch::exp(logp - old_logp);
  const torch::Tensor l1 = ratio * adv;
  const torch::Tensor l2 = torch::clamp(ratio, 1.0 - clip_range, 1.0 + clip_range) * adv;
  return -torch::min(l1, l2).mean();
}

torch::Tensor PpoValueLoss(const torch::Tensor& values, const torch::Tensor& old_values, const torch::Tensor& returns,
                           double clip_range_vf) {
  torch::Tensor v = values;
  if (clip_range_vf > 0.0) v = old_values + torch::clamp(values - old_values, -clip_range_vf, clip_range_vf);
  return (returns - v).pow(2).mean();
}

torch::Tensor GaussianLogProb(const torch::Tensor& x, const torch::Tensor& mean, const torch::Tensor& log_std) {
  const torch::Tensor z = (x - mean) * torch::exp(-log_std);
  return (-0.5 * z.pow(2) - log_std - 0.5 * std::log(2.0 * M_PI)).sum(-1);
}

torch::Tensor SacAlphaLoss(const torch::Tensor& log_alpha, const torch::Tensor& logp, double target_entropy) {
  return -(log_alpha * (logp + target_entropy).detach()).mean();
}

torch::Tensor Td3SmoothedAction(const torch::Tensor& target_action, const torch::Tensor& eps, double noise_std,
                                double noise_clip) {
  const torch::Tensor noise = torch::clamp(eps * noise_std, -noise_clip, noise_clip);
  return torch::clamp(target_action + noise, -1.0, 1.0);
}

std::pair<torch::Tensor, torch::Tensor> SquashedGaussianSample(const torch::Tensor& mean, const torch::Tensor& log_std,
                                                               const torch::Tensor& eps) {
  const torch::Tensor u = mean + torch::exp(log_std) * eps;
  const torch::Tensor a = torch::tanh(u);
  // log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2u))
  const torch::Tensor corr = (2.0 * (std::log(2.0) - u - torch::softplus(-2.0 * u))).sum(-1);
  // GaussianLogProb(u, mean, log_std) with (u - mean) / std replaced by eps, which it equals:
  // the same value and gradients in fewer operations (the eps terms carry no gradient).
  const torch::Tensor gauss =
      (eps.pow(2).sum(-1) * -0.5 - 0.5 * std::log(2.0 * M_PI) * static_cast<double>(eps.size(-1))) - log_std.sum(-1);
  return {a, gauss - corr};
}

torch::Tensor FromRows(const std::vector<float>& data, int64_t rows, int64_t cols) {
  ADVSHIELD_CHECK(static_cast<int64_t>(data.size()) >= rows * cols);
  return torch::from_blob(const_cast<float*>(data.data()), {rows, cols}, torch::kFloat32).clone();
}

}  // namespace advshield::learn
