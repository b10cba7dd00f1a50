#include "advshield/bo/acquisition.h"

#include <nlopt.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numeric>

#include "advshield/core/error.h"

namespace advshield::bo {
namespace {

constexpr double kInvSqrt2 = 0.7071067811865476;
constexpr double kInvSqrt2Pi = 0.3989422804014327;

struct NloptDeleter {
  void operator()(nlopt_opt o) const { nlopt_destroy(o); }
};
using NloptPtr = std::unique_ptr<std::remove_pointer_t<nlopt_opt>, NloptDeleter>;

struct RefineContext {
  Gp* gp;
  nlopt_opt opt;
  double y_best;
  double xi;
  Vec best_x;
  double best = std::numeric_limits<double>::infinity();  // lowest -EI seen
  int evaluations = 0;
};

double NegEi(unsigned n, const double* x, double* grad, void* data) {
  auto* c = static_cast<RefineContext*>(data);
  const double ei = ExpectedImprovementAt(*c->gp, std::span<const double>(x, n), c->y_best, c->xi, grad);
  ++c->evaluations;
  // scipy tests max |projected gradient| <= pgtol = 1e-5 at its iterates (the start and accepted
  // points), never at line-search trials; here: at the start and at every new best point.
  const bool iterate = c->evaluations == 1 || -ei < c->best;
  if (-ei < c->best) {
    c->best = -ei;
    c->best_x = Eigen::Map<const Vec>(x, n);
  }
  if (grad) {
    double pg = 0.0;
    for (unsigned j = 0; j < n; ++j) {
      grad[j] = -grad[j];
      const double gj = grad[j] < 0.0 ? std::max(x[j] - 1.0, grad[j]) : std::min(x[j], grad[j]);
      pg = std::max(pg, std::abs(gj));
    }
    if (iterate && pg <= 1e-5) nlopt_force_stop(c->opt);
  }
  return -ei;
}

}  // namespace

double ExpectedImprovement(double mu, double sigma, double y_best, double xi, double* dei_dmu, double* dei_dsigma) {
  if (!(sigma > 0.0)) {
    if (dei_dmu) *dei_dmu = 0.0;
    if (dei_dsigma) *dei_dsigma = 0.0;
    return 0.0;
  }
  const double imp = y_best - xi - mu;
  const double z = imp / sigma;
  const double cdf = 0.5 * std::erfc(-z * kInvSqrt2);
  const double pdf = kInvSqrt2Pi * std::exp(-0.5 * z * z);
  if (dei_dmu) *dei_dmu = -cdf;
  if (dei_dsigma) *dei_dsigma = pdf;
  return imp * cdf + sigma * pdf;
}

double ExpectedImprovementAt(Gp& gp, std::span<const double> u, double y_best, double xi, double* grad) {
  const int d = gp.Dim();
  double mu, sigma;
  if (!grad) {
    gp.Predict(u, &mu, &sigma);
    return ExpectedImprovement(mu, sigma, y_best, xi);
  }
  // Small fixed-size scratch on the stack for the usual dimensions; heap only beyond 64.
  double stack_buf[128];
  std::vector<double> heap_buf;
  double* buf = stack_buf;
  if (d > 64) {
    heap_buf.resize(2 * static_cast<size_t>(d));
    buf = heap_buf.data();
  }
  double* dmu = buf;
  double* dsigma = buf + d;
  gp.Predict(u, &mu, &sigma, dmu, dsigma);
  double de_dmu, de_dsigma;
  const double ei = ExpectedImprovement(mu, sigma, y_best, xi, &de_dmu, &de_dsigma);
  for (int j = 0; j < d; ++j) grad[j] = sigma > 0.0 ? de_dmu * dmu[j] + de_dsigma * dsigma[j] : 0.0;
  return ei;
}

Proposal MaximizeEi(Gp& gp, double y_best, const AcquisitionOptions& o, Rng& rng) {
  const int d = gp.Dim();
  ADVSHIELD_CHECK(d >= 1 && o.n_candidates >= 1 && o.block >= 1 && o.n_restarts >= 0);
  const int keep = std::max(1, std::min(o.n_restarts, o.n_candidates));
  const bool region = o.lower.size() > 0;
  ADVSHIELD_CHECK(!region || (o.lower.size() == d && o.upper.size() == d && o.center.size() == d));
  const Vec lower = region ? o.lower : Vec::Zero(d), upper = region ? o.upper : Vec::Ones(d);

  // Best `keep` candidates so far: EI values (descending) and points (columns).
  std::vector<double> top_ei;
  Mat top_u(d, keep);
  top_ei.reserve(keep);

  const int block = std::min(o.block, o.n_candidates);
  Mat c(block, d);
  Vec mu(block), sigma(block);
  Vec imp_buf(block), bound_buf(block);
  std::vector<int> survivors;
  int exact_candidates = 0;
  survivors.reserve(static_cast<size_t>(block));
  for (int start = 0; start < o.n_candidates; start += block) {
    const int rows = std::min(block, o.n_candidates - start);
    for (int b = 0; b < rows; ++b) {
      if (!region) {
        for (int j = 0; j < d; ++j) c(b, j) = rng.Uniform();
        continue;
      }
      bool moved = false;
      for (int j = 0; j < d; ++j) {
        const bool perturb = rng.Uniform() < o.perturb_prob;
        const double v = lower[j] + rng.Uniform() * (upper[j] - lower[j]);
        c(b, j) = perturb ? v : o.center[j];
        moved = moved || perturb;
      }
      if (!moved) {
        const int j = static_cast<int>(rng.Below(static_cast<uint64_t>(d)));
        c(b, j) = lower[j] + rng.Uniform() * (upper[j] - lower[j]);
      }
    }
    // Screening: EI grows with sigma, so an upper bound of sigma gives one of EI, and with the
    // Mills-ratio bound Phi(-t) >= t phi(t) / (1 + t^2) (t >= 0),
    //   EI(I, sigma) <= max(I, 0) + sigma phi(z) / (1 + z^2),  z = I / sigma,
    // which needs one vectorised exp instead of erfc. A candidate whose bound cannot beat the
    // list's worst entry at the block start is skipped without its exact sigma and EI; the list
    // that results is the one exact EI everywhere gives (the slack covers rounding).
    gp.PredictMeanBlock(c.topRows(rows), mu, sigma);
    {
      auto m = mu.head(rows).array();
      auto s = sigma.head(rows).array();
      auto imp = imp_buf.head(rows).array();
      auto bound = bound_buf.head(rows).array();
      imp = (y_best - o.xi) - m;
      bound = (imp / s).square();  // z^2; +inf or NaN where sigma is 0
      bound = imp.max(0.0) + kInvSqrt2Pi * s * (-0.5 * bound).exp() / (1.0 + bound);
    }
    const double worst_at_start = static_cast<int>(top_ei.size()) == keep ? top_ei.back() : -1.0;
    survivors.clear();
    for (int b = 0; b < rows; ++b) {
      if (!(bound_buf[b] * (1.0 + 1e-9) <= worst_at_start)) survivors.push_back(b);  // NaN survives
    }
    gp.ExactSigmaRows(survivors, sigma);
    exact_candidates += static_cast<int>(survivors.size());
    for (const int b : survivors) {
      const double worst = static_cast<int>(top_ei.size()) == keep ? top_ei.back() : -1.0;
      const double imp = y_best - o.xi - mu[b];
      if (std::max(imp, 0.0) + kInvSqrt2Pi * sigma[b] <= worst) continue;
      const double ei = ExpectedImprovement(mu[b], sigma[b], y_best, o.xi);
      if (ei <= worst) continue;
      int pos = static_cast<int>(top_ei.size());
      if (pos < keep) {
        top_ei.push_back(ei);
      } else {
        pos = keep - 1;
      }
      while (pos > 0 && top_ei[pos - 1] < ei) {
        top_ei[pos] = top_ei[pos - 1];
        top_u.col(pos) = top_u.col(pos - 1);
        --pos;
      }
      top_ei[pos] = ei;
      top_u.col(pos) = c.row(b).transpose();
    }
  }

  Proposal out;
  out.exact_candidates = exact_candidates;
  const int found = static_cast<int>(top_ei.size());
  if (o.n_restarts == 0) {
    for (int i = 0; i < found; ++i) {
      out.points.push_back(top_u.col(i));
      out.ei.push_back(top_ei[i]);
    }
    return out;
  }

  NloptPtr opt(nlopt_create(NLOPT_LD_LBFGS, static_cast<unsigned>(d)));
  nlopt_set_lower_bounds(opt.get(), lower.data());
  nlopt_set_upper_bounds(opt.get(), upper.data());
  nlopt_set_maxeval(opt.get(), 2 * o.maxiter);
  // scipy's factr = 1e7: stop when the decrease is below 1e7 eps max(|f|, 1).
  nlopt_set_ftol_rel(opt.get(), 2.220446049250313e-09);
  nlopt_set_ftol_abs(opt.get(), 2.220446049250313e-09);
  nlopt_set_vector_storage(opt.get(), 10);
  Vec x(d);
  std::vector<std::pair<double, Vec>> results;
  for (int i = 0; i < found; ++i) {
    RefineContext ctx{&gp, opt.get(), y_best, o.xi, top_u.col(i), -top_ei[i], 0};
    nlopt_set_min_objective(opt.get(), NegEi, &ctx);
    x = top_u.col(i);
    double f = 0.0;
    nlopt_optimize(opt.get(), x.data(), &f);  // on failure the best point seen is kept
    out.ei_evaluations += ctx.evaluations;
    results.emplace_back(-ctx.best, ctx.best_x.cwiseMax(lower).cwiseMin(upper));
  }
  std::stable_sort(results.begin(), results.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  for (auto& r : results) {
    out.ei.push_back(r.first);
    out.points.push_back(std::move(r.second));
  }
  return out;
}

}  // namespace advshield::bo
