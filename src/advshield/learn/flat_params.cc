#include "advshield/learn/flat_params.h"

#include <cmath>

#include "advshield/core/error.h"

namespace advshield::learn::detail {

FlatParams::FlatParams(std::vector<torch::Tensor> params) : params_(std::move(params)) {
  ADVSHIELD_CHECK(!params_.empty());
  Repack();
}

void FlatParams::Repack() {
  torch::NoGradGuard ng;
  int64_t total = 0;
  for (const auto& p : params_) {
    ADVSHIELD_CHECK(p.scalar_type() == torch::kFloat32 && p.is_leaf());
    total += p.numel();
  }
  values_ = torch::empty({total}, torch::kFloat32);
  grads_ = torch::zeros({total}, torch::kFloat32);
  int64_t offset = 0;
  for (auto& p : params_) {
    const int64_t n = p.numel();
    torch::Tensor value = values_.narrow(0, offset, n).view(p.sizes());
    value.copy_(p);
    p.set_data(value);
    p.mutable_grad() = grads_.narrow(0, offset, n).view(p.sizes());
    offset += n;
  }
}

void FlatParams::RequireGrad(bool on) {
  for (auto& p : params_) p.requires_grad_(on);
}

void PolyakUpdate(FlatParams& target, const FlatParams& source, double tau) {
  ADVSHIELD_CHECK(target.Size() == source.Size());
  torch::NoGradGuard ng;
  target.Values().mul_(1.0 - tau).add_(source.Values(), tau);
}

FlatAdam::FlatAdam(FlatParams& params, double learning_rate, double eps, double beta1, double beta2)
    : params_(&params),
      lr_(learning_rate),
      eps_(eps),
      beta1_(beta1),
      beta2_(beta2),
      m_(torch::zeros({params.Size()}, torch::kFloat32)),
      v_(torch::zeros({params.Size()}, torch::kFloat32)) {}

void FlatAdam::Step() {
  torch::NoGradGuard ng;
  ++steps_;
  const double correction1 = 1.0 - std::pow(beta1_, static_cast<double>(steps_));
  const double correction2 = 1.0 - std::pow(beta2_, static_cast<double>(steps_));
  const torch::Tensor& g = params_->Grads();
  m_.mul_(beta1_).add_(g, 1.0 - beta1_);
  v_.mul_(beta2_).addcmul_(g, g, 1.0 - beta2_);
  const torch::Tensor denom = (v_.sqrt() / std::sqrt(correction2)).add_(eps_);
  params_->Values().addcdiv_(m_, denom, -lr_ / correction1);
}

void FlatAdam::Save(torch::serialize::OutputArchive& root, const std::string& key) const {
  root.write(key + "_m", m_);
  root.write(key + "_v", v_);
  root.write(key + "_steps", torch::tensor({steps_}, torch::kInt64));
}

void FlatAdam::Load(torch::serialize::InputArchive& root, const std::string& key) {
  torch::Tensor m, v, steps;
  if (!root.try_read(key + "_m", m) || !root.try_read(key + "_v", v) || !root.try_read(key + "_steps", steps)) {
    ThrowInput(
        "the checkpoint has no optimiser state '{}': it was written by an older advshield (before the packed "
        "optimiser); start the training afresh without --resume",
        key);
  }
  if (m.numel() != params_->Size() || v.numel() != params_->Size()) {
    ThrowInput(
        "the checkpoint's optimiser state '{}' has {} values but the networks have {}; resume with the same "
        "'hidden' widths",
        key, m.numel(), params_->Size());
  }
  m_ = m.to(torch::kFloat32).contiguous();
  v_ = v.to(torch::kFloat32).contiguous();
  steps_ = steps[0].item<int64_t>();
}

}  // namespace advshield::learn::detail
