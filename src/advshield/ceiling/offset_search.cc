#include "advshield/ceiling/offset_search.h"

#include <algorithm>
#include <cmath>

#include "advshield/core/error.h"
#include "advshield/core/rng.h"

namespace advshield {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
// Candidates a batching base steps together. Wider batches call the base less often, but the
// candidates after the one that stops the search run alongside it for nothing: on the hopper
// ceiling with a numpy network, widths 2, 4, 8, 16, 32 took 10.8, 10.1, 9.8, 10.4, 12.6 s
// (docs/benchmarks.md).
constexpr int kBatchWidth = 8;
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
  candidates_.resize(static_cast<size_t>(opt_.samples));
  records_.resize(static_cast<size_t>(opt_.samples));
}

double OffsetSearch::Fly(const SimState& start, int window, const Vec& offsets, uint64_t policy_seed,
                         double& robustness, size_t base) {
  const int plan = std::min(opt_.plan_steps, window);
  const int knots = std::max(1, std::min(opt_.knots, plan));
  ADVSHIELD_CHECK(base < bases_.size() && offsets.size() == knots * env_->Spec().ActionDim());
  records_[0].resize(window, env_->Spec().ActionDim());
  thetas_.resize(std::max<size_t>(thetas_.size(), 1));
  thetas_[0] = offsets;
  RolloutOne(0, start, window, *bases_[base], plan, knots, policy_seed);
  robustness = candidates_[0].robustness;
  return Score(candidates_[0], kInf);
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
  out.base = 0;
  out.actions.resize(window, m);
  for (RowMat& r : records_) r.resize(window, m);
  thetas_.resize(static_cast<size_t>(opt_.samples));
  for (Vec& th : thetas_) th.setZero(dim);
  auto keep = [&](double score, int c, size_t base) {
    // The candidate's rows after its last simulated step were not reached.
    const auto ran = static_cast<Eigen::Index>(std::min<int64_t>(candidates_[static_cast<size_t>(c)].steps, window));
    out.actions.topRows(ran) = records_[static_cast<size_t>(c)].topRows(ran);
    out.actions.bottomRows(window - ran).setZero();
    out.offsets = thetas_[static_cast<size_t>(c)];
    out.best_score = score;
    out.base = static_cast<int>(base);
  };
  for (size_t b = 0; b < bases_.size(); ++b) {
    const Policy* base = bases_[b];
    const bool together = base->BatchesAcrossEpisodes() && opt_.samples > 1;
    const int width = std::min(opt_.samples, kBatchWidth);
    if (together) {
      while (clones_.size() < static_cast<size_t>(width)) clones_.push_back(env_->Clone());
    }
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
      // The draws do not depend on the rollouts, so all are made first.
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
      }
      for (int c = 0; c < opt_.samples; ++c) {
        if (!together) {
          RolloutOne(c, start, window, *base, plan, knots, policy_seed);
        } else if (c % width == 0) {
          RolloutTogether(c, std::min(width, opt_.samples - c), start, window, *base, plan, knots, policy_seed,
                          stop_above);
        }
        const Candidate& k = candidates_[static_cast<size_t>(c)];
        const Vec& th = thetas_[static_cast<size_t>(c)];
        const double rob = k.robustness;
        out.steps += k.steps;
        double score = Score(k, robustness_cap);
        if (opt_.offset_weight > 0.0) {
          double squares = 0.0;
          for (int d = 0; d < dim; ++d) {
            const double z = th[d] / half_[d % m];
            squares += z * z;
          }
          score -= opt_.offset_weight * squares / dim;
        }
        scores_[static_cast<size_t>(c)] = score;
        out.robustness = std::max(out.robustness, rob);
        if (Stops(c, stop_above)) {
          keep(score, c, b);
          out.stopped = true;
          out.robustness = rob;
          return out;
        }
        if (score > out.best_score) keep(score, c, b);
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

void OffsetSearch::Begin(Candidate& k, const SimState& start, int window, uint64_t policy_seed) {
  k.env->Restore(start);
  k.ctx = ActContext();
  k.ctx.rng.Seed(policy_seed);
  k.ctx.plant = k.env;
  k.env->Variables(work_.vars);
  k.robustness = spec_.Robustness(work_.vars);
  k.t = 0;
  k.steps = 0;
  k.running = k.robustness > 0.0 && window > 0;
  k.survived = k.robustness > 0.0 ? window + 1 : 0;
}

void OffsetSearch::Advance(int c, std::span<double> action, int window, int plan, int knots) {
  Candidate& k = candidates_[static_cast<size_t>(c)];
  const Vec& theta = thetas_[static_cast<size_t>(c)];
  const int m = static_cast<int>(action.size());
  const int t = k.t;
  if (t < plan) {
    const int seg = static_cast<int>(static_cast<int64_t>(t) * knots / plan);
    for (int j = 0; j < m; ++j) {
      action[static_cast<size_t>(j)] =
          std::clamp(action[static_cast<size_t>(j)] + theta[seg * m + j], low_[j], high_[j]);
    }
  }
  RowMat& record = records_[static_cast<size_t>(c)];
  for (int j = 0; j < m; ++j) record(t, j) = action[static_cast<size_t>(j)];
  const StepResult r = k.env->Step(action);
  ++k.steps;
  k.env->Variables(work_.vars);
  const double l = r.diverged ? -kInf : spec_.Robustness(work_.vars);
  k.robustness = std::min(k.robustness, l);
  k.t = t + 1;
  if (!(l > 0.0)) {
    k.survived = t + 1;
    k.running = false;
  } else if (k.t == window) {
    k.running = false;
  }
}

double OffsetSearch::Score(const Candidate& k, double cap) const {
  const double r = std::isfinite(k.robustness) ? std::clamp(std::min(k.robustness, cap), -1.0, 1.0) : -1.0;
  return k.survived + 0.49 * r;
}

void OffsetSearch::RolloutOne(int c, const SimState& start, int window, const Policy& base, int plan, int knots,
                              uint64_t policy_seed) {
  Candidate& k = candidates_[static_cast<size_t>(c)];
  k.env = env_.get();
  Begin(k, start, window, policy_seed);
  while (k.running) {
    env_->Observe(work_.obs);
    k.ctx.step = k.t;
    k.ctx.steps_left = window - k.t;
    base.Act(work_.obs, work_.action, k.ctx);
    Advance(c, work_.action, window, plan, knots);
  }
}

bool OffsetSearch::Stops(int c, double stop_above) const {
  return candidates_[static_cast<size_t>(c)].robustness > stop_above &&
         (opt_.offset_weight == 0.0 || (thetas_[static_cast<size_t>(c)].array() == 0.0).all());
}

void OffsetSearch::RolloutTogether(int first, int count, const SimState& start, int window, const Policy& base,
                                   int plan, int knots, uint64_t policy_seed, double stop_above) {
  const int end = first + count;
  for (int c = first; c < end; ++c) {
    Candidate& k = candidates_[static_cast<size_t>(c)];
    k.env = clones_[static_cast<size_t>(c - first)].get();
    Begin(k, start, window, policy_seed);
  }
  const auto obs_dim = static_cast<Eigen::Index>(work_.obs.size());
  const auto action_dim = static_cast<size_t>(work_.action.size());
  int last = end;       // one past the last candidate still needed
  int decided = first;  // candidates before it have ended without stopping the search
  for (;;) {
    // Once the first candidate that stops the search has ended, the later ones are not read.
    while (decided < last && !candidates_[static_cast<size_t>(decided)].running) {
      if (Stops(decided, stop_above)) {
        last = decided + 1;
        break;
      }
      ++decided;
    }
    batch_index_.clear();
    batch_contexts_.clear();
    for (int c = first; c < last; ++c) {
      Candidate& k = candidates_[static_cast<size_t>(c)];
      if (!k.running) continue;
      batch_index_.push_back(c);
      batch_contexts_.push_back(&k.ctx);
    }
    if (batch_index_.empty()) return;
    const auto n = static_cast<Eigen::Index>(batch_index_.size());
    if (batch_obs_.cols() != n) batch_obs_.resize(obs_dim, n);
    for (Eigen::Index i = 0; i < n; ++i) {
      Candidate& k = candidates_[static_cast<size_t>(batch_index_[static_cast<size_t>(i)])];
      k.env->Observe(std::span<double>(batch_obs_.col(i).data(), static_cast<size_t>(obs_dim)));
      k.ctx.step = k.t;
      k.ctx.steps_left = window - k.t;
    }
    base.ActBatch(batch_obs_, batch_actions_, batch_contexts_);
    ADVSHIELD_CHECK(batch_actions_.rows() == static_cast<Eigen::Index>(action_dim) && batch_actions_.cols() == n);
    for (Eigen::Index i = 0; i < n; ++i) {
      Advance(batch_index_[static_cast<size_t>(i)], std::span<double>(batch_actions_.col(i).data(), action_dim), window,
              plan, knots);
    }
  }
}

}  // namespace advshield
