// Parameters packed into one contiguous tensor, and Adam and Polyak averaging on it
// (docs/benchmarks.md "Training throughput"). At the 64-64 networks of the zoo an update is
// bound by the number of tensor operations, not by arithmetic: torch::optim::Adam costs about
// ten operations (and a string-keyed state lookup) per parameter tensor, a Polyak average two.
// On the packed tensor both are a handful of operations for the whole network.
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

namespace advshield::learn::detail {

/// The parameters `params` (float leaf tensors) packed into one 1-D tensor of their values and
/// one of their gradients: afterwards each parameter is a view of the first (so in-place
/// updates of Values() are updates of the parameters) and its gradient a view of the second
/// (backward accumulates into Grads()). Keeps `params` in their order.
class FlatParams {
 public:
  explicit FlatParams(std::vector<torch::Tensor> params);

  /// Packs again: needed after something re-pointed a parameter to other storage (loading a
  /// module from an archive does). Values are kept; gradients are zeroed.
  void Repack();

  torch::Tensor& Values() { return values_; }
  const torch::Tensor& Values() const { return values_; }
  torch::Tensor& Grads() { return grads_; }
  void ZeroGrad() { grads_.zero_(); }
  int64_t Size() const { return values_.numel(); }
  /// Sets requires_grad of every parameter: off while a loss backpropagates through these
  /// parameters to its inputs only (no weight gradients are computed).
  void RequireGrad(bool on);

 private:
  std::vector<torch::Tensor> params_;
  torch::Tensor values_, grads_;
};

/// target <- (1 - tau) target + tau source, over two FlatParams packed from modules of the
/// same shapes in the same order. tau in [0, 1].
void PolyakUpdate(FlatParams& target, const FlatParams& source, double tau);

/// Adam on a FlatParams: torch::optim::Adam's update (bias-corrected moments, eps added to the
/// root of the second moment; no weight decay, no amsgrad), as whole-tensor operations.
class FlatAdam {
 public:
  FlatAdam(FlatParams& params, double learning_rate, double eps, double beta1 = 0.9, double beta2 = 0.999);
  /// One update from the gradients in params.Grads().
  void Step();
  int64_t Steps() const { return steps_; }
  void Save(torch::serialize::OutputArchive& root, const std::string& key) const;
  /// InputError when the archive has no such state (a checkpoint of an older build).
  void Load(torch::serialize::InputArchive& root, const std::string& key);

 private:
  FlatParams* params_;
  double lr_, eps_, beta1_, beta2_;
  torch::Tensor m_, v_;
  int64_t steps_ = 0;
};

}  // namespace advshield::learn::detail
