#include "advshield/learn/torchscript_policy.h"

#include <torch/script.h>

#include <mutex>

#include "advshield/core/error.h"
#include "advshield/envs/env.h"

namespace advshield::learn {
namespace {

class TorchScriptPolicy final : public Policy {
 public:
  TorchScriptPolicy(torch::jit::Module module, std::string path, int obs_dim, int action_dim)
      : module_(std::move(module)), path_(std::move(path)), obs_dim_(obs_dim), action_dim_(action_dim) {}
  int ObsDim() const override { return obs_dim_; }
  int ActionDim() const override { return action_dim_; }
  std::string Describe() const override { return "torchscript " + path_; }
  void Act(std::span<const double> obs, std::span<double> action, ActContext&) const override {
    Mat o(obs_dim_, 1);
    for (int i = 0; i < obs_dim_; ++i) o(i, 0) = obs[i];
    Mat a;
    Run(o, a);
    for (int j = 0; j < action_dim_; ++j) action[j] = a(j, 0);
  }
  void ActBatch(const Mat& obs, Mat& actions, std::span<ActContext* const>) const override { Run(obs, actions); }

  /// obs: obs_dim x n -> actions: action_dim x n. Serialised: one forward at a time.
  void Run(const Mat& obs, Mat& actions) const {
    const int64_t n = obs.cols();
    torch::Tensor x = torch::empty({n, obs_dim_}, torch::kFloat32);
    float* px = x.data_ptr<float>();
    for (int64_t j = 0; j < n; ++j) {
      for (int i = 0; i < obs_dim_; ++i) px[j * obs_dim_ + i] = static_cast<float>(obs(i, j));
    }
    torch::Tensor y;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      torch::NoGradGuard no_grad;
      y = module_.forward({x}).toTensor().to(torch::kFloat64).contiguous();
    }
    if (y.numel() != n * action_dim_) {
      ThrowInput("TorchScript policy '{}' returned {} numbers for {} observations; expected {} per observation", path_,
                 y.numel(), n, action_dim_);
    }
    actions.resize(action_dim_, n);
    const double* py = y.data_ptr<double>();
    for (int64_t j = 0; j < n; ++j) {
      for (int i = 0; i < action_dim_; ++i) actions(i, j) = py[j * action_dim_ + i];
    }
  }

 private:
  mutable torch::jit::Module module_;
  mutable std::mutex mutex_;
  std::string path_;
  int obs_dim_, action_dim_;
};

}  // namespace

std::unique_ptr<Policy> LoadTorchScriptPolicy(const std::string& path, const Env& env) {
  torch::jit::Module module;
  try {
    module = torch::jit::load(path);
  } catch (const std::exception& e) {
    std::string msg = e.what();
    msg = msg.substr(0, msg.find('\n'));
    ThrowInput("cannot load TorchScript policy '{}' (save it with torch.jit.save): {}", path, msg);
  }
  module.eval();
  const EnvSpec& s = env.Spec();
  torch::Tensor y;
  try {
    torch::NoGradGuard no_grad;
    y = module.forward({torch::zeros({1, s.ObsDim()}, torch::kFloat32)}).toTensor();
  } catch (const std::exception& e) {
    std::string msg = e.what();
    msg = msg.substr(0, msg.find('\n'));
    ThrowInput("TorchScript policy '{}' fails on a float32 input of shape [1, {}] (env '{}'): {}", path, s.ObsDim(),
               s.name, msg);
  }
  if (y.numel() != s.ActionDim()) {
    ThrowInput("TorchScript policy '{}' outputs {} numbers for one observation but env '{}' has {} actions", path,
               y.numel(), s.name, s.ActionDim());
  }
  return std::make_unique<TorchScriptPolicy>(std::move(module), path, s.ObsDim(), s.ActionDim());
}

}  // namespace advshield::learn
