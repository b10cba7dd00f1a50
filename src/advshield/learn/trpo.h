// The natural-gradient step of TRPO (Schulman et al. 2015; docs/learning.md "TRPO"): the
// surrogate objective's gradient is preconditioned by the Fisher matrix of the policy (the
// Hessian of the mean KL divergence, applied as a product by double back-propagation) with
// conjugate gradients, scaled to the KL bound and shortened by a backtracking line search
// until the KL bound holds and the surrogate improves. Internal to learn/ (includes libtorch).
#pragma once

#include <torch/torch.h>

#include <functional>
#include <utility>
#include <vector>

namespace advshield::learn {

/// Gradient of the scalar `y` w.r.t. `params`, flattened into one vector (in params order).
/// `create_graph` keeps it differentiable (for Hessian-vector products).
torch::Tensor FlatGrad(const torch::Tensor& y, const std::vector<torch::Tensor>& params, bool create_graph);

/// Solves A x = b for a symmetric positive definite A given as the product `apply` (x0 = 0),
/// stopping after `max_steps` iterations or when the squared residual falls below `tolerance`.
torch::Tensor ConjugateGradient(const std::function<torch::Tensor(const torch::Tensor&)>& apply, const torch::Tensor& b,
                                int max_steps, double tolerance = 1e-10);

/// KL(new || old) of diagonal Gaussians, summed over the m action dims and averaged over the
/// T rows: means T x m, log stds broadcastable to T x m.
torch::Tensor DiagGaussianKl(const torch::Tensor& mean_new, const torch::Tensor& log_std_new,
                             const torch::Tensor& mean_old, const torch::Tensor& log_std_old);

struct TrpoStepOptions {
  double target_kl = 0.01;                    ///< Bound on the mean KL(new || old) of an accepted step.
  double cg_damping = 0.1;                    ///< Added to the Fisher-vector product: (F + damping I) v.
  int cg_max_steps = 15;                      ///< Conjugate-gradient iterations.
  double line_search_shrinking_factor = 0.8;  ///< Step scale factor per rejected trial.
  int line_search_max_iter = 10;              ///< Trials before the step is abandoned.
};

struct TrpoStepResult {
  bool accepted = false;  ///< A trial met both conditions; otherwise the parameters are restored.
  int trials = 0;         ///< Line-search trials evaluated.
  double objective_before = 0.0, objective_after = 0.0;  ///< Surrogate at the old and the new parameters.
  double kl = 0.0;                                       ///< Mean KL of the accepted step (0 if none).
  double max_step = 0.0;  ///< Step length sqrt(2 target_kl / s' (F + damping I) s) along s.
};

/// The surrogate objective and the mean KL(new || old) at the current parameters.
using SurrogateAndKl = std::function<std::pair<torch::Tensor, torch::Tensor>()>;

/// (F + damping I) v, with F the Hessian of the KL whose flattened gradient `grad_kl` was made
/// with create_graph (F is the Fisher matrix at the old parameters, where the KL is zero).
torch::Tensor FisherVectorProduct(const torch::Tensor& grad_kl, const std::vector<torch::Tensor>& params,
                                  const torch::Tensor& v, double damping);

/// One TRPO policy step on `params` (the actor's parameters, modified in place).
TrpoStepResult TrpoPolicyStep(const std::vector<torch::Tensor>& params, const SurrogateAndKl& evaluate,
                              const TrpoStepOptions& options);

}  // namespace advshield::learn
