#include "advshield/ceiling/offset_search.h"

#include <algorithm>
#include <cmath>

#include "advshield/core/error.h"
#include "advshield/core/rng.h"

namespace advshield {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

void CheckSamplingOptions(const SamplingOptions& o, const char* what) {
  schema::Validate(o, what);
  if (!(o.offset_weight >= 0.0 && o.offset_weight <= kMaxOffsetWeight)) {
    ThrowInput("{}: offset_weight {} must be in [0, {}] (a safe plan must outscore an unsafe one)", what,
               o.offset_weight, kMaxOffsetWeight);
  }
}

OffsetSearch::OffsetSearch(const Env& env, const Spec& spec, std::vector<const Policy*> bases,
                           const SamplingOptions& options)
    : env_(env.Clone()), spec_(spec), bases_(std::move(bases)), opt_(options), work_(env.Spec()) {
  const Box& b = env.Spec().action_bounds;
  const int m = env.Spec().ActionDim();
  low_.resize(m);
  high_.resize(m);
  half_.resize(m);
  for (int j = 0; j < m; ++j) {
    low_[j] = b.low[j];
    high_[j] = b.high[j];
    half_[j] = std::isfinite(b.high[j] - b.low[j]) ? 0.5 * (b.high[j] - b.low[j]) : 1.0;
  }
  scores_.resize(static_cast<size_t>(opt_.samples));
  order_.resize(static_cast<size_t>(opt_.samples));
}

void OffsetSearch::StepFirstAction(const SimState& start, SimState& next) {
  ADVSHIELD_CHECK(out_.actions.rows() > 0);
  env_->Restore(start);
  for (Eigen::Index j = 0; j < out_.actions.cols(); ++j) work_.action[static_cast<size_t>(j)] = out_.actions(0, j);
  env_->Step(work_.action);
  env_->Save(next);
}

const OffsetSearch::Outcome& OffsetSearch::Run(const SimState& start, int window, uint64_t seed, uint64_t policy_seed,
                                               double stop_above, double robustness_cap, const Vec* warm) {
  const int m = env_->Spec().ActionDim();
  const int plan = std::min(opt_.plan_steps, window);
  const int knots = std::max(1, std::min(opt_.knots, plan));
  const int dim = knots * m;
  ADVSHIELD_CHECK(warm == nullptr || warm->size() == dim);
  Rng rng(seed);
  Outcome& out = out_;
  out.stopped = false;
  out.robustness = out.best_score = -kInf;
  out.steps = 0;
  out.offsets.setZero(dim);
  out.actions.resize(window, m);
  scratch_.resize(window, m);
  thetas_.resize(static_cast<size_t>(opt_.samples));
  for (Vec& th : thetas_) th.setZero(dim);
  auto keep = [&](double score, int64_t steps_before, const Vec& theta) {
    // The candidate simulated out.steps - steps_before steps; its later rows were not reached.
    const auto ran = static_cast<Eigen::Index>(std::min<int64_t>(out.steps - steps_before, window));
    out.actions.topRows(ran) = scratch_.topRows(ran);
    out.actions.bottomRows(window - ran).setZero();
    out.offsets = theta;
    out.best_score = score;
  };
  for (size_t b = 0; b < bases_.size(); ++b) {
    const Policy* base = bases_[b];
    Vec& mean = mean_;
    Vec& sd = sd_;
    // With a warm start the first iteration tries the base itself (candidate 0), then the
    // warm offsets (candidate 1, the mean), then samples around them.
    const bool warmed = b == 0 && warm != nullptr;
    if (warmed) {
      mean = *warm;
    } else {
      mean.setZero(dim);
    }
    sd.resize(dim);
    for (int s = 0; s < knots; ++s) sd.segment(s * m, m) = opt_.init_std * half_;
    for (int it = 0; it < opt_.iterations; ++it) {
      const int mean_index = warmed && it == 0 ? 1 : 0;
      for (int c = 0; c < opt_.samples; ++c) {
        Vec& th = thetas_[static_cast<size_t>(c)];
        if (c < mean_index) {
          th.setZero();
        } else {
          for (int d = 0; d < dim; ++d) {
            const double bound = 2.0 * half_[d % m];
            th[d] = c == mean_index ? mean[d] : std::clamp(mean[d] + sd[d] * rng.Normal(), -bound, bound);
          }
        }
        double rob = 0.0;
        const int64_t steps_before = out.steps;
        double score =
            Rollout(start, window, *base, th, plan, knots, policy_seed, robustness_cap, scratch_, out.steps, rob);
        bool is_base = true;
        if (opt_.offset_weight > 0.0) {
          double squares = 0.0;
          for (int d = 0; d < dim; ++d) {
            const double z = th[d] / half_[d % m];
            squares += z * z;
            is_base = is_base && th[d] == 0.0;
          }
          score -= opt_.offset_weight * squares / dim;
        }
        scores_[static_cast<size_t>(c)] = score;
        out.robustness = std::max(out.robustness, rob);
        if (rob > stop_above && (opt_.offset_weight == 0.0 || is_base)) {
          keep(score, steps_before, th);
          out.stopped = true;
          out.robustness = rob;
          return out;
        }
        if (score > out.best_score) keep(score, steps_before, th);
      }
      for (int c = 0; c < opt_.samples; ++c) order_[static_cast<size_t>(c)] = c;
      std::sort(order_.begin(), order_.end(), [&](int a, int b) {
        return scores_[static_cast<size_t>(a)] > scores_[static_cast<size_t>(b)] ||
               (scores_[static_cast<size_t>(a)] == scores_[static_cast<size_t>(b)] && a < b);
      });
      const int elites = std::clamp(opt_.elites, 1, opt_.samples);
      mean.setZero();
      for (int e = 0; e < elites; ++e) mean += thetas_[static_cast<size_t>(order_[static_cast<size_t>(e)])];
      mean /= elites;
      Vec& var = var_;
      var.setZero(dim);
      for (int e = 0; e < elites; ++e) {
        var += (thetas_[static_cast<size_t>(order_[static_cast<size_t>(e)])] - mean).cwiseAbs2();
      }
      for (int d = 0; d < dim; ++d) sd[d] = std::max(std::sqrt(var[d] / elites), 0.05 * half_[d % m]);
    }
  }
  return out;
}

// One candidate rollout; returns its score and sets `robustness` to its min robustness (it
// stops at the first violation). Row t of `record` gets the action applied at step t.
double OffsetSearch::Rollout(const SimState& start, int window, const Policy& base, const Vec& theta, int plan,
                             int knots, uint64_t policy_seed, double cap, RowMat& record, int64_t& steps,
                             double& robustness) {
  const int m = env_->Spec().ActionDim();
  env_->Restore(start);
  ActContext ctx;
  ctx.rng.Seed(policy_seed);
  ctx.plant = env_.get();
  env_->Variables(work_.vars);
  robustness = spec_.Robustness(work_.vars);
  int survived = window + 1;
  if (!(robustness > 0.0)) {
    survived = 0;
  } else {
    for (int t = 0; t < window; ++t) {
      env_->Observe(work_.obs);
      ctx.step = t;
      base.Act(work_.obs, work_.action, ctx);
      if (t < plan) {
        const int seg = static_cast<int>(static_cast<int64_t>(t) * knots / plan);
        for (int j = 0; j < m; ++j) {
          const double a = work_.action[static_cast<size_t>(j)] + theta[seg * m + j];
          work_.action[static_cast<size_t>(j)] = std::clamp(a, low_[j], high_[j]);
        }
      }
      for (int j = 0; j < m; ++j) record(t, j) = work_.action[static_cast<size_t>(j)];
      const StepResult r = env_->Step(work_.action);
      ++steps;
      env_->Variables(work_.vars);
      const double l = r.diverged ? -kInf : spec_.Robustness(work_.vars);
      robustness = std::min(robustness, l);
      if (!(l > 0.0)) {
        survived = t + 1;
        break;
      }
    }
  }
  const double r = std::isfinite(robustness) ? std::clamp(std::min(robustness, cap), -1.0, 1.0) : -1.0;
  return survived + 0.49 * r;
}

}  // namespace advshield
