#include "advshield/bo/bo.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "advshield/bo/acquisition.h"
#include "advshield/core/error.h"
#include "advshield/core/rng.h"
#include "advshield/core/timing.h"

namespace advshield::bo {
namespace {

constexpr double kClamp = 1e100;

void ValidateBox(const Vec& low, const Vec& high) {
  if (low.size() < 1) ThrowInput("the search box has dimension 0; give at least one dimension");
  if (low.size() != high.size()) {
    ThrowInput("the search box has {} lower and {} upper bounds; give one of each per dimension", low.size(),
               high.size());
  }
  for (Eigen::Index j = 0; j < low.size(); ++j) {
    if (!std::isfinite(low[j]) || !std::isfinite(high[j])) {
      ThrowInput("search box dimension {} has non-finite bounds [{}, {}]; give finite bounds", j, low[j], high[j]);
    }
    if (!(low[j] < high[j])) {
      ThrowInput("search box dimension {} has low {} >= high {}; give low < high", j, low[j], high[j]);
    }
  }
}

// y values as the GP sees them (see Minimize's contract).
void SanitizeForGp(const std::vector<Evaluation>& evals, Vec* y) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const auto& e : evals) {
    if (std::isfinite(e.y)) {
      lo = std::min(lo, std::clamp(e.y, -kClamp, kClamp));
      hi = std::max(hi, std::clamp(e.y, -kClamp, kClamp));
    }
  }
  if (!std::isfinite(lo)) lo = hi = 0.0;
  for (size_t i = 0; i < evals.size(); ++i) {
    const double v = evals[i].y;
    (*y)[static_cast<Eigen::Index>(i)] = std::isfinite(v) ? std::clamp(v, -kClamp, kClamp) : (v == -HUGE_VAL ? lo : hi);
  }
}

bool Better(double a, double b) {  // a < b with NaN as +inf
  if (std::isnan(a)) return false;
  if (std::isnan(b)) return true;
  return a < b;
}

// Appends an evaluation and updates best; returns the callback's verdict.
bool Record(BoResult* r, const Vec& x, double y, const Callback& callback) {
  r->evaluations.push_back({x, y});
  const int i = static_cast<int>(r->evaluations.size()) - 1;
  if (r->best < 0 || Better(y, r->evaluations[r->best].y)) r->best = i;
  return !callback || callback(r->evaluations.back(), i);
}

}  // namespace

void CheckBoOptions(const BoOptions& o, const std::string& where, const schema::NameOf& name_of) {
  schema::Validate(o, where, name_of);
  if (!std::isfinite(o.xi) || !std::isfinite(o.noise) || !std::isfinite(o.duplicate_tol)) {
    ThrowInput("{}: '{}', '{}' and '{}' must be finite", where, name_of("xi"), name_of("noise"),
               name_of("duplicate_tol"));
  }
  if (o.n_calls < o.n_initial) {
    ThrowInput("{}: '{}' ({}) is below '{}' ({}); BO needs at least as many calls as initial points", where,
               name_of("calls"), o.n_calls, name_of("initial"), o.n_initial);
  }
}

void ValidateOptions(const Vec& low, const Vec& high, const BoOptions& o) {
  ValidateBox(low, high);
  CheckBoOptions(o, "bo settings");
}

BoResult Minimize(const Objective& f, const Vec& low, const Vec& high, const BoOptions& o, uint64_t seed,
                  const Callback& callback) {
  ValidateOptions(low, high, o);
  const double cpu_start = ThreadCpuSeconds();
  const int d = static_cast<int>(low.size());
  const Vec span = high - low;
  Rng rng(StreamSeed(seed, 0));        // initial points and acquisition candidates (skopt's shared rng)
  Rng hyper_rng(StreamSeed(seed, 1));  // likelihood restarts, fixed for the whole run (as in skopt)

  GpOptions gpo;
  gpo.kernel = o.kernel;
  gpo.fit_noise = o.fit_noise;
  gpo.noise = o.noise;
  Gp gp(gpo);
  Vec lb, ub;
  Gp::LogBounds(gpo, d, &lb, &ub);
  std::vector<Vec> restarts;
  for (int i = 0; i < o.n_hyper_restarts; ++i) {
    Vec t(lb.size());
    for (Eigen::Index k = 0; k < t.size(); ++k) t[k] = hyper_rng.Uniform(lb[k], ub[k]);
    restarts.push_back(t);
  }
  AcquisitionOptions ao;
  ao.xi = o.xi;
  ao.n_candidates = o.n_candidates;
  ao.n_restarts = o.n_acq_restarts;
  ao.maxiter = o.acq_maxiter;

  BoResult result;
  result.evaluations.reserve(o.n_calls);
  Mat u_all(d, o.n_calls);
  Vec y_gp(o.n_calls);
  Vec u(d), x(d);
  Vec previous_theta;
  std::vector<Vec> starts;
  for (int call = 0; call < o.n_calls; ++call) {
    if (call < o.n_initial) {
      for (int j = 0; j < d; ++j) u[j] = rng.Uniform();
    } else {
      SanitizeForGp(result.evaluations, &y_gp);
      gp.SetData(u_all.leftCols(call), y_gp.head(call));
      starts.clear();
      starts.push_back(o.warm_start_hyper && previous_theta.size() == gp.NumHyper() ? previous_theta
                                                                                    : gp.DefaultTheta());
      for (const Vec& r : restarts) starts.push_back(r);
      int lml_evals = 0;
      gp.Fit(starts, &lml_evals);
      result.likelihood_evaluations += lml_evals;
      previous_theta = gp.theta();
      const Proposal p = MaximizeEi(gp, y_gp.head(call).minCoeff(), ao, rng);
      result.acquisition_evaluations += p.ei_evaluations;
      u = p.points.front();
      if (o.avoid_duplicates) {
        auto duplicate = [&](const Vec& v) {
          for (int i = 0; i < call; ++i) {
            if ((u_all.col(i) - v).cwiseAbs().maxCoeff() < o.duplicate_tol) return true;
          }
          return false;
        };
        size_t k = 0;
        while (k < p.points.size() && duplicate(p.points[k])) ++k;
        if (k < p.points.size()) {
          u = p.points[k];
        } else {
          do {
            for (int j = 0; j < d; ++j) u[j] = rng.Uniform();
          } while (duplicate(u));
        }
      }
    }
    u = u.cwiseMax(0.0).cwiseMin(1.0);
    u_all.col(call) = u;
    x = low.array() + u.array() * span.array();
    const double y = f(std::span<const double>(x.data(), d));
    const bool go_on = Record(&result, x, y, callback);
    result.cpu_seconds = ThreadCpuSeconds() - cpu_start;
    if (!go_on) break;
  }
  return result;
}

BoResult MinimizeRandom(const Objective& f, const Vec& low, const Vec& high, int n_calls, uint64_t seed,
                        const Callback& callback) {
  ValidateBox(low, high);
  if (n_calls < 1) ThrowInput("n_calls {} must be at least 1", n_calls);
  const double cpu_start = ThreadCpuSeconds();
  const int d = static_cast<int>(low.size());
  Rng rng(StreamSeed(seed, 0));
  BoResult result;
  result.evaluations.reserve(n_calls);
  Vec x(d);
  for (int call = 0; call < n_calls; ++call) {
    for (int j = 0; j < d; ++j) x[j] = low[j] + rng.Uniform() * (high[j] - low[j]);
    const double y = f(std::span<const double>(x.data(), d));
    const bool go_on = Record(&result, x, y, callback);
    result.cpu_seconds = ThreadCpuSeconds() - cpu_start;
    if (!go_on) break;
  }
  return result;
}

}  // namespace advshield::bo
