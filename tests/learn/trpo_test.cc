#include "advshield/learn/trpo.h"

#include <gtest/gtest.h>

#include <cmath>

namespace advshield::learn {
namespace {

// A linear Gaussian policy mean = X W' (T x m) with a learnable log std (m), in double.
struct LinearGaussian {
  torch::Tensor x, w, log_std, w_old, log_std_old;
  LinearGaussian(int64_t t, int64_t n, int64_t m, uint64_t seed) {
    torch::manual_seed(seed);
    const auto o = torch::TensorOptions().dtype(torch::kFloat64);
    x = torch::randn({t, n}, o);
    w_old = torch::randn({m, n}, o);
    log_std_old = 0.3 * torch::randn({m}, o);
    w = w_old.clone().requires_grad_(true);
    log_std = log_std_old.clone().requires_grad_(true);
  }
  std::vector<torch::Tensor> Params() const { return {w, log_std}; }
  torch::Tensor Kl() const { return DiagGaussianKl(x.matmul(w.t()), log_std, x.matmul(w_old.t()), log_std_old); }
};

TEST(Trpo, FisherVectorProductMatchesTheAnalyticFisherAndAFiniteDifference) {
  LinearGaussian p(200, 4, 3, 1);
  const torch::Tensor grad_kl = FlatGrad(p.Kl(), p.Params(), true);
  EXPECT_LT(grad_kl.abs().max().item<double>(), 1e-12);  // the KL is minimal (zero) at the old policy
  torch::manual_seed(7);
  const torch::Tensor v = torch::randn({12 + 3}, torch::kFloat64);
  const torch::Tensor fv = FisherVectorProduct(grad_kl, p.Params(), v, 0.0);
  // Analytic: the W block is V (X'X / T) / sigma^2 row by row, the log-std block 2 v.
  const torch::Tensor vw = v.slice(0, 0, 12).view({3, 4});
  const torch::Tensor sigma2 = torch::exp(2.0 * p.log_std_old).unsqueeze(1);
  const torch::Tensor analytic_w = vw.matmul(p.x.t().matmul(p.x) / 200.0) / sigma2;
  EXPECT_LT((fv.slice(0, 0, 12).view({3, 4}) - analytic_w).abs().max().item<double>(), 1e-10);
  EXPECT_LT((fv.slice(0, 12, 15) - 2.0 * v.slice(0, 12, 15)).abs().max().item<double>(), 1e-10);
  // Central difference of the KL gradient along v.
  const double h = 1e-5;
  auto grad_at = [&](double step) {
    torch::NoGradGuard ng;
    LinearGaussian q = p;
    q.w = (p.w_old + step * vw).clone().requires_grad_(true);
    q.log_std = (p.log_std_old + step * v.slice(0, 12, 15)).clone().requires_grad_(true);
    torch::AutoGradMode on(true);
    return FlatGrad(q.Kl(), q.Params(), false);
  };
  const torch::Tensor fd = (grad_at(h) - grad_at(-h)) / (2.0 * h);
  EXPECT_LT((fd - fv).abs().max().item<double>(), 1e-6 * (1.0 + fv.abs().max().item<double>()));
  // Damping adds damping * v.
  const torch::Tensor damped = FisherVectorProduct(grad_kl, p.Params(), v, 0.1);
  EXPECT_LT((damped - fv - 0.1 * v).abs().max().item<double>(), 1e-12);
}

TEST(Trpo, ConjugateGradientSolvesASymmetricPositiveDefiniteSystem) {
  torch::manual_seed(2);
  const torch::Tensor m = torch::randn({6, 6}, torch::kFloat64);
  const torch::Tensor a = m.matmul(m.t()) + 0.5 * torch::eye(6, torch::kFloat64);
  const torch::Tensor b = torch::randn({6}, torch::kFloat64);
  const torch::Tensor x = ConjugateGradient([&](const torch::Tensor& v) { return a.matmul(v); }, b, 50, 1e-24);
  EXPECT_LT((a.matmul(x) - b).abs().max().item<double>(), 1e-9);
  // In exact arithmetic CG ends in n = 6 steps; one step is the steepest-descent step.
  const torch::Tensor x1 = ConjugateGradient([&](const torch::Tensor& v) { return a.matmul(v); }, b, 1);
  const double alpha = b.dot(b).item<double>() / b.dot(a.matmul(b)).item<double>();
  EXPECT_LT((x1 - alpha * b).abs().max().item<double>(), 1e-12);
}

TEST(Trpo, AcceptedStepsKeepTheKlBoundAndImproveTheSurrogate) {
  LinearGaussian p(300, 4, 2, 3);
  torch::manual_seed(5);
  const torch::Tensor actions = p.x.matmul(p.w_old.t()) + torch::randn({300, 2}, torch::kFloat64);
  const torch::Tensor adv = torch::randn({300}, torch::kFloat64);
  auto logp = [&](const torch::Tensor& w, const torch::Tensor& log_std) {
    const torch::Tensor z = (actions - p.x.matmul(w.t())) / torch::exp(log_std);
    return (-0.5 * z.pow(2) - log_std - 0.5 * std::log(2.0 * M_PI)).sum(-1);
  };
  const torch::Tensor old_logp = logp(p.w_old, p.log_std_old).detach();
  const SurrogateAndKl evaluate = [&] {
    return std::make_pair((adv * torch::exp(logp(p.w, p.log_std) - old_logp)).mean(), p.Kl());
  };
  for (double target : {0.01, 0.05}) {
    {
      torch::NoGradGuard ng;
      p.w.copy_(p.w_old);
      p.log_std.copy_(p.log_std_old);
    }
    TrpoStepOptions o;
    o.target_kl = target;
    const TrpoStepResult r = TrpoPolicyStep(p.Params(), evaluate, o);
    ASSERT_TRUE(r.accepted) << target;
    const auto [objective, kl] = evaluate();
    EXPECT_LT(kl.item<double>(), target);
    EXPECT_NEAR(kl.item<double>(), r.kl, 1e-12);
    EXPECT_GT(objective.item<double>(), r.objective_before);
    EXPECT_GT(r.kl, 0.3 * target) << "the step should use a good part of the trust region";
  }
  // With a zero advantage nothing improves the surrogate: the step is refused and undone.
  const torch::Tensor zero = torch::zeros({300}, torch::kFloat64);
  const SurrogateAndKl flat = [&] {
    return std::make_pair((zero * torch::exp(logp(p.w, p.log_std) - old_logp)).mean(), p.Kl());
  };
  const torch::Tensor before = p.w.detach().clone();
  const TrpoStepResult r = TrpoPolicyStep(p.Params(), flat, TrpoStepOptions{});
  EXPECT_FALSE(r.accepted);
  EXPECT_TRUE(torch::equal(p.w.detach(), before));
}

}  // namespace
}  // namespace advshield::learn
