#include "advshield/bo/bo.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <span>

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

// y values as the GP sees them (see Minimize's contract), into y[0 .. evals.size()).
void SanitizeForGp(std::span<const Evaluation> evals, Vec* y) {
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

TrustRegion::TrustRegion(const BoOptions& o, int dim)
    : length_init_(o.turbo_length_init),
      length_min_(o.turbo_length_min),
      length_max_(o.turbo_length_max),
      success_tolerance_(o.turbo_success_tolerance),
      failure_tolerance_(o.turbo_failure_tolerance > 0 ? o.turbo_failure_tolerance : std::max(4, dim)) {
  Restart();
}

void TrustRegion::Restart() {
  length_ = length_init_;
  best_ = std::numeric_limits<double>::infinity();
  successes_ = failures_ = 0;
}

void TrustRegion::Seed(double y) {
  if (Better(y, best_)) best_ = y;
}

bool TrustRegion::Observe(double y) {
  const bool success =
      !std::isnan(y) && (std::isinf(best_) && best_ > 0 ? y < best_ : y < best_ - 1e-3 * std::fabs(best_));
  if (Better(y, best_)) best_ = y;
  if (success) {
    ++successes_;
    failures_ = 0;
  } else {
    successes_ = 0;
    ++failures_;
  }
  if (successes_ == success_tolerance_) {
    length_ = std::min(2.0 * length_, length_max_);
    successes_ = 0;
  } else if (failures_ == failure_tolerance_) {
    length_ /= 2.0;
    failures_ = 0;
  }
  return success;
}

void CheckBoOptions(const BoOptions& o, const std::string& where, const schema::NameOf& name_of) {
  schema::Validate(o, where, name_of);
  if (!std::isfinite(o.xi) || !std::isfinite(o.noise) || !std::isfinite(o.duplicate_tol)) {
    ThrowInput("{}: '{}', '{}' and '{}' must be finite", where, name_of("xi"), name_of("noise"),
               name_of("duplicate_tol"));
  }
  if (!(o.turbo_length_min < o.turbo_length_init && o.turbo_length_init <= o.turbo_length_max)) {
    ThrowInput("{}: '{}' {}, '{}' {} and '{}' {} must satisfy min < init <= max", where, name_of("turbo_length_min"),
               o.turbo_length_min, name_of("turbo_length_init"), o.turbo_length_init, name_of("turbo_length_max"),
               o.turbo_length_max);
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

HashingEmbedding HashingEmbedding::Draw(int dims, int e, uint64_t seed) {
  ADVSHIELD_CHECK(dims >= 1 && e >= 1);
  Rng rng(StreamSeed(seed, 2));
  HashingEmbedding h;
  for (int i = 0; i < dims; ++i) {
    h.bucket.push_back(static_cast<int>(rng.Below(static_cast<uint64_t>(e))));
    h.sign.push_back(rng.Below(2) == 0 ? 1.0 : -1.0);
  }
  return h;
}

void HashingEmbedding::Map(const Vec& low, const Vec& high, std::span<const double> y, std::span<double> x) const {
  for (size_t i = 0; i < bucket.size(); ++i) {
    const double centre = 0.5 * (low[static_cast<Eigen::Index>(i)] + high[static_cast<Eigen::Index>(i)]);
    const double half = 0.5 * (high[static_cast<Eigen::Index>(i)] - low[static_cast<Eigen::Index>(i)]);
    x[i] = centre + sign[i] * y[static_cast<size_t>(bucket[i])] * half;
  }
}

int EmbeddingDims(const BoOptions& o, int dims) {
  if (o.embedding_dims > 0) return std::min(o.embedding_dims, dims);
  return std::max(1, static_cast<int>(std::lround(0.2 * dims)));
}

namespace {

// HeSBO: GP-EI over [-1,1]^e on f composed with the embedding; the result in box points.
BoResult MinimizeInEmbedding(const Objective& f, const Vec& low, const Vec& high, const BoOptions& o, uint64_t seed,
                             const Callback& callback) {
  const int d = static_cast<int>(low.size());
  const int e = EmbeddingDims(o, d);
  const HashingEmbedding h = HashingEmbedding::Draw(d, e, seed);
  BoOptions inner = o;
  inner.method = "gp-ei";
  Vec x(d);
  const Objective g = [&](std::span<const double> y) {
    h.Map(low, high, y, std::span<double>(x.data(), static_cast<size_t>(d)));
    return f(std::span<const double>(x.data(), static_cast<size_t>(d)));
  };
  BoResult result;
  const Callback record = [&](const Evaluation& ev, int) {  // the box point of every evaluation
    Vec xi(d);
    h.Map(low, high, std::span<const double>(ev.x.data(), static_cast<size_t>(e)),
          std::span<double>(xi.data(), static_cast<size_t>(d)));
    return Record(&result, xi, ev.y, callback);
  };
  const BoResult in_embedding = Minimize(g, Vec::Constant(e, -1.0), Vec::Constant(e, 1.0), inner, seed, record);
  result.cpu_seconds = in_embedding.cpu_seconds;
  result.likelihood_evaluations = in_embedding.likelihood_evaluations;
  result.acquisition_evaluations = in_embedding.acquisition_evaluations;
  return result;
}

}  // namespace

BoResult Minimize(const Objective& f, const Vec& low, const Vec& high, const BoOptions& o, uint64_t seed,
                  const Callback& callback) {
  ValidateOptions(low, high, o);
  if (o.method == "hesbo") return MinimizeInEmbedding(f, low, high, o, seed, callback);
  const double cpu_start = ThreadCpuSeconds();
  const int d = static_cast<int>(low.size());
  const Vec span = high - low;
  Rng rng(StreamSeed(seed, 0));        // initial points and acquisition candidates (skopt's shared rng)
  Rng hyper_rng(StreamSeed(seed, 1));  // likelihood restarts, fixed for the whole run (as in skopt)

  GpOptions gpo;
  gpo.kernel = o.kernel;
  gpo.fit_noise = o.fit_noise;
  gpo.noise = o.noise;
  const bool turbo = o.method == "turbo";
  if (turbo) {  // TuRBO's local GP: its bounds of the length scales, amplitude and noise
    gpo.length_low = 0.005;
    gpo.length_high = 2.0;
    gpo.amplitude_low = 0.05;
    gpo.amplitude_high = 20.0;
    gpo.noise_low = 5e-4;
    gpo.noise_high = 0.2;
  }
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
  // TuRBO: the region, the first call of the current restart and its initial points still due.
  TrustRegion region(o, d);
  int restart_first = 0;
  int initial_left = o.n_initial;
  for (int call = 0; call < o.n_calls; ++call) {
    const bool initial = initial_left > 0;
    if (initial) {
      for (int j = 0; j < d; ++j) u[j] = rng.Uniform();
      --initial_left;
    } else {
      // The GP's data: every point (GP-EI) or the current restart's (TuRBO).
      const int first = turbo ? restart_first : 0;
      const int m = call - first;
      const std::span<const Evaluation> evals(result.evaluations.data() + first, static_cast<size_t>(m));
      SanitizeForGp(evals, &y_gp);
      gp.SetData(u_all.middleCols(first, m), y_gp.head(m));
      starts.clear();
      starts.push_back(o.warm_start_hyper && previous_theta.size() == gp.NumHyper() ? previous_theta
                                                                                    : gp.DefaultTheta());
      for (const Vec& r : restarts) starts.push_back(r);
      int lml_evals = 0;
      gp.Fit(starts, &lml_evals);
      result.likelihood_evaluations += lml_evals;
      previous_theta = gp.theta();
      Eigen::Index best_local = 0;
      const double y_best = y_gp.head(m).minCoeff(&best_local);
      if (turbo) {
        // Sides proportional to the length scales, volume side^d, clipped to the box.
        Vec w = gp.LengthScales();
        double log_sum = 0.0;  // (a scalar loop: GCC 12 warns inside Eigen's vectorised log)
        for (int j = 0; j < d; ++j) log_sum += std::log(w[j]);
        w /= std::exp(log_sum / d);
        ao.center = u_all.col(first + best_local);
        ao.lower.resize(d);
        ao.upper.resize(d);
        for (int j = 0; j < d; ++j) {
          ao.lower[j] = std::max(0.0, ao.center[j] - 0.5 * region.length() * w[j]);
          ao.upper[j] = std::min(1.0, ao.center[j] + 0.5 * region.length() * w[j]);
        }
        ao.perturb_prob = std::min(1.0, o.turbo_perturb_dims / d);
      }
      const Proposal p = MaximizeEi(gp, y_best, ao, rng);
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
    if (turbo) {
      if (initial) {
        region.Seed(y);
      } else {
        region.Observe(y);
      }
      if (region.NeedsRestart()) {
        region.Restart();
        restart_first = call + 1;
        initial_left = o.n_initial;
      }
    }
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
