#include "advshield/learn/trpo.h"

#include <cmath>

namespace advshield::learn {

torch::Tensor FlatGrad(const torch::Tensor& y, const std::vector<torch::Tensor>& params, bool create_graph) {
  const std::vector<torch::Tensor> g = torch::autograd::grad({y}, params, /*grad_outputs=*/{}, /*retain_graph=*/true,
                                                             create_graph, /*allow_unused=*/true);
  std::vector<torch::Tensor> flat;
  flat.reserve(g.size());
  for (size_t i = 0; i < g.size(); ++i) {
    flat.push_back(g[i].defined() ? g[i].reshape(-1) : torch::zeros({params[i].numel()}, params[i].options()));
  }
  return torch::cat(flat);
}

torch::Tensor ConjugateGradient(const std::function<torch::Tensor(const torch::Tensor&)>& apply, const torch::Tensor& b,
                                int max_steps, double tolerance) {
  torch::Tensor x = torch::zeros_like(b);
  torch::Tensor r = b.clone(), p = b.clone();
  double rr = r.dot(r).item<double>();
  for (int k = 0; k < max_steps && rr > tolerance; ++k) {
    const torch::Tensor ap = apply(p);
    const double alpha = rr / p.dot(ap).item<double>();
    x = x + alpha * p;
    r = r - alpha * ap;
    const double rr_next = r.dot(r).item<double>();
    p = r + (rr_next / rr) * p;
    rr = rr_next;
  }
  return x;
}

torch::Tensor DiagGaussianKl(const torch::Tensor& mean_new, const torch::Tensor& log_std_new,
                             const torch::Tensor& mean_old, const torch::Tensor& log_std_old) {
  // KL(N(mu1, s1^2) || N(mu0, s0^2)) = log(s0 / s1) + (s1^2 + (mu1 - mu0)^2) / (2 s0^2) - 1/2 per dim.
  const torch::Tensor var_old = torch::exp(2.0 * log_std_old);
  const torch::Tensor per_dim = (log_std_old - log_std_new) +
                                (torch::exp(2.0 * log_std_new) + (mean_new - mean_old).pow(2)) / (2.0 * var_old) - 0.5;
  return per_dim.expand_as(mean_new).sum(-1).mean();
}

torch::Tensor FisherVectorProduct(const torch::Tensor& grad_kl, const std::vector<torch::Tensor>& params,
                                  const torch::Tensor& v, double damping) {
  return FlatGrad((grad_kl * v.detach()).sum(), params, false) + damping * v;
}

TrpoStepResult TrpoPolicyStep(const std::vector<torch::Tensor>& params, const SurrogateAndKl& evaluate,
                              const TrpoStepOptions& o) {
  TrpoStepResult res;
  const auto [objective, kl] = evaluate();
  res.objective_before = objective.item<double>();
  const torch::Tensor g = FlatGrad(objective, params, false).detach();
  const torch::Tensor grad_kl = FlatGrad(kl, params, true);
  auto fvp = [&](const torch::Tensor& v) { return FisherVectorProduct(grad_kl, params, v, o.cg_damping).detach(); };
  const torch::Tensor s = ConjugateGradient(fvp, g, o.cg_max_steps);
  const double shs = s.dot(fvp(s)).item<double>();
  res.max_step = shs > 0.0 ? std::sqrt(2.0 * o.target_kl / shs) : 0.0;
  std::vector<torch::Tensor> original;
  for (const auto& p : params) original.push_back(p.detach().clone());
  torch::NoGradGuard no_grad;
  auto set_params = [&](double scale) {
    int64_t at = 0;
    for (size_t i = 0; i < params.size(); ++i) {
      const int64_t n = params[i].numel();
      params[i].copy_(original[i] + scale * s.slice(0, at, at + n).view_as(params[i]));
      at += n;
    }
  };
  double coeff = 1.0;
  for (int trial = 0; trial < o.line_search_max_iter && res.max_step > 0.0; ++trial) {
    set_params(coeff * res.max_step);
    const auto [new_objective, new_kl] = evaluate();
    ++res.trials;
    const double obj = new_objective.item<double>(), k = new_kl.item<double>();
    if (k < o.target_kl && obj > res.objective_before) {
      res.accepted = true;
      res.objective_after = obj;
      res.kl = k;
      return res;
    }
    coeff *= o.line_search_shrinking_factor;
  }
  set_params(0.0);
  res.objective_after = res.objective_before;
  return res;
}

}  // namespace advshield::learn
