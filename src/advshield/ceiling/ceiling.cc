#include "advshield/ceiling/ceiling.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>

#include "advshield/ceiling/linear_recovery.h"
#include "advshield/core/error.h"
#include "advshield/core/parallel.h"
#include "advshield/core/rng.h"
#include "advshield/core/timing.h"
#include "advshield/envs/classic/linear_env.h"
#include "advshield/eval/eval_json.h"

namespace advshield {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// Restores nominal state k of `set`'s evaluation `i` and applies its perturbation.
void StartAt(Env& env, const NominalTrajectory& nominal, const AttackSet& set, int64_t i) {
  const AttackEvaluation& e = set.evals[static_cast<size_t>(i)];
  env.Restore(nominal.snapshots[static_cast<size_t>(e.k)]);
  env.Perturb(set.box.dims, e.delta);
}

/// The window the attack's rollout from nominal state k covered, or the one asked for.
int WindowAt(const AttackSet& set, const NominalTrajectory& nominal, int k, int window_option) {
  if (window_option > 0) return window_option;
  return set.options.horizon < 0 ? nominal.Horizon() - k : set.options.horizon;
}

/// The cross-entropy search of SamplingOptions for one worker (owns an env clone).
class SamplingSearch {
 public:
  SamplingSearch(const Env& env, const Spec& spec, std::vector<const Policy*> bases, const SamplingOptions& options)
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
  }

  struct Outcome {
    bool safe = false;
    double robustness = -kInf;
    RowMat actions;  ///< The safe sequence (window x m), when safe.
    int64_t steps = 0;
  };

  /// Searches from snapshot `start` over `window` steps; `seed` drives the offsets and
  /// `policy_seed` the base controllers' streams.
  Outcome Run(const SimState& start, int window, uint64_t seed, uint64_t policy_seed) {
    const int m = env_->Spec().ActionDim();
    const int plan = std::min(opt_.plan_steps, window);
    const int knots = std::max(1, std::min(opt_.knots, plan));
    const int dim = knots * m;
    Rng rng(seed);
    Outcome out;
    std::vector<Vec> thetas(static_cast<size_t>(opt_.samples), Vec::Zero(dim));
    std::vector<double> scores(static_cast<size_t>(opt_.samples));
    std::vector<int> order(static_cast<size_t>(opt_.samples));
    for (const Policy* base : bases_) {
      Vec mean = Vec::Zero(dim), sd(dim);
      for (int s = 0; s < knots; ++s) sd.segment(s * m, m) = opt_.init_std * half_;
      for (int it = 0; it < opt_.iterations; ++it) {
        for (int c = 0; c < opt_.samples; ++c) {
          Vec& th = thetas[static_cast<size_t>(c)];
          for (int d = 0; d < dim; ++d) {
            const double bound = 2.0 * half_[d % m];
            th[d] = c == 0 ? mean[d] : std::clamp(mean[d] + sd[d] * rng.Normal(), -bound, bound);
          }
          double rob = 0.0;
          const double score = Rollout(start, window, *base, th, plan, knots, policy_seed, nullptr, out.steps, rob);
          scores[static_cast<size_t>(c)] = score;
          out.robustness = std::max(out.robustness, rob);
          if (rob > 0.0) {  // a certificate: record its actions (the rollout is deterministic)
            out.safe = true;
            out.actions.resize(window, m);
            Rollout(start, window, *base, th, plan, knots, policy_seed, &out.actions, out.steps, rob);
            out.robustness = rob;
            return out;
          }
        }
        for (int c = 0; c < opt_.samples; ++c) order[static_cast<size_t>(c)] = c;
        std::sort(order.begin(), order.end(), [&](int a, int b) {
          return scores[static_cast<size_t>(a)] > scores[static_cast<size_t>(b)] ||
                 (scores[static_cast<size_t>(a)] == scores[static_cast<size_t>(b)] && a < b);
        });
        const int elites = std::clamp(opt_.elites, 1, opt_.samples);
        mean.setZero();
        for (int e = 0; e < elites; ++e) mean += thetas[static_cast<size_t>(order[static_cast<size_t>(e)])];
        mean /= elites;
        Vec var = Vec::Zero(dim);
        for (int e = 0; e < elites; ++e) {
          var += (thetas[static_cast<size_t>(order[static_cast<size_t>(e)])] - mean).cwiseAbs2();
        }
        for (int d = 0; d < dim; ++d) sd[d] = std::max(std::sqrt(var[d] / elites), 0.05 * half_[d % m]);
      }
    }
    return out;
  }

 private:
  /// One candidate rollout; returns its score (steps survived, then robustness) and sets
  /// `robustness` to its min robustness (stops at the first violation).
  double Rollout(const SimState& start, int window, const Policy& base, const Vec& theta, int plan, int knots,
                 uint64_t policy_seed, RowMat* record, int64_t& steps, double& robustness) {
    const int m = env_->Spec().ActionDim();
    env_->Restore(start);
    ActContext ctx;
    ctx.rng.Seed(policy_seed);
    env_->Variables(work_.vars);
    robustness = spec_.Robustness(work_.vars);
    int survived = window + 1;
    if (!(robustness > 0.0)) {
      survived = 0;
    } else {
      for (int t = 0; t < window; ++t) {
        env_->Observe(work_.obs);
        base.Act(work_.obs, work_.action, ctx);
        if (t < plan) {
          const int seg = static_cast<int>(static_cast<int64_t>(t) * knots / plan);
          for (int j = 0; j < m; ++j) {
            const double a = work_.action[static_cast<size_t>(j)] + theta[seg * m + j];
            work_.action[static_cast<size_t>(j)] = std::clamp(a, low_[j], high_[j]);
          }
        }
        if (record) {
          for (int j = 0; j < m; ++j) (*record)(t, j) = work_.action[static_cast<size_t>(j)];
        }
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
    const double r = std::isfinite(robustness) ? std::clamp(robustness, -1.0, 1.0) : -1.0;
    return survived + 0.49 * r;
  }

  std::unique_ptr<Env> env_;
  const Spec& spec_;
  std::vector<const Policy*> bases_;
  SamplingOptions opt_;
  RolloutWorkspace work_;
  Vec low_, high_, half_;
};

std::vector<int64_t> ChooseStates(const AttackSet& set, int64_t max_states, uint64_t seed) {
  std::vector<int64_t> unsafe;
  for (size_t i = 0; i < set.evals.size(); ++i) {
    if (set.evals[i].unsafe) unsafe.push_back(static_cast<int64_t>(i));
  }
  if (max_states > 0 && static_cast<int64_t>(unsafe.size()) > max_states) {
    Rng rng(StreamSeed(seed, 0));
    for (int64_t a = 0; a < max_states; ++a) {  // partial Fisher-Yates
      const auto b = a + static_cast<int64_t>(rng.Below(static_cast<uint64_t>(static_cast<int64_t>(unsafe.size()) - a)));
      std::swap(unsafe[static_cast<size_t>(a)], unsafe[static_cast<size_t>(b)]);
    }
    unsafe.resize(static_cast<size_t>(max_states));
    std::sort(unsafe.begin(), unsafe.end());
  }
  return unsafe;
}

}  // namespace

const char* RecoveryLabelName(RecoveryLabel label) {
  switch (label) {
    case RecoveryLabel::kUnrecoverable: return "unrecoverable";
    case RecoveryLabel::kRecoverable: return "recoverable";
    case RecoveryLabel::kUnknown: return "unknown";
  }
  return "unknown";
}

int64_t CeilingResult::Count(RecoveryLabel label) const {
  return std::count_if(states.begin(), states.end(), [&](const CeilingState& s) { return s.label == label; });
}

int64_t CeilingResult::ReplayedSafe() const {
  return std::count_if(states.begin(), states.end(), [](const CeilingState& s) {
    return s.label == RecoveryLabel::kRecoverable && s.replay_robustness > 0.0;
  });
}

int64_t CeilingResult::Find(int64_t eval_index) const {
  const auto it = std::lower_bound(states.begin(), states.end(), eval_index,
                                   [](const CeilingState& s, int64_t i) { return s.eval_index < i; });
  return it != states.end() && it->eval_index == eval_index ? it - states.begin() : -1;
}

double ReplayCertificate(const Env& proto, const Spec& spec, const NominalTrajectory& nominal, const AttackSet& set,
                         int64_t eval_index, const RowMat& actions) {
  ADVSHIELD_CHECK(eval_index >= 0 && eval_index < static_cast<int64_t>(set.evals.size()));
  auto env = proto.Clone();
  StartAt(*env, nominal, set, eval_index);
  RolloutWorkspace work(proto.Spec());
  env->Variables(work.vars);
  double rob = spec.Robustness(work.vars);
  for (Eigen::Index t = 0; t < actions.rows(); ++t) {
    for (Eigen::Index j = 0; j < actions.cols(); ++j) work.action[static_cast<size_t>(j)] = actions(t, j);
    const StepResult r = env->Step(work.action);
    env->Variables(work.vars);
    rob = std::min(rob, r.diverged ? -kInf : spec.Robustness(work.vars));
  }
  return rob;
}

CeilingResult ComputeCeiling(const Env& env, const Policy& victim, const Spec& spec, const NominalTrajectory& nominal,
                             const AttackSet& set, const CeilingOptions& options, const Policy* fallback) {
  const Stopwatch clock;
  const EnvSpec& es = env.Spec();
  if (nominal.snapshots.empty() || nominal.Horizon() != set.nominal.trajectory.actions.rows()) {
    ThrowInput("ceiling: the nominal trajectory ({} steps) is not the attack set's ({} steps)", nominal.Horizon(),
               set.nominal.trajectory.actions.rows());
  }
  if (options.window == 0 || options.window < -1 || options.window > es.horizon) {
    ThrowInput("ceiling window {} must be -1 (the attack's own) or in [1, {}] (the horizon of env '{}')", options.window,
               es.horizon, es.name);
  }
  const auto* linear = dynamic_cast<const LinearEnv*>(&env);
  std::string method = options.method;
  if (method == "auto") method = linear != nullptr && spec.AffineConjunction() ? "lp" : "sampling";
  if (method != "lp" && method != "sampling") {
    ThrowInput("ceiling method '{}' is not one of auto, lp, sampling", options.method);
  }
  std::optional<LinearSafetyProblem> problem;
  if (method == "lp") {
    if (linear == nullptr) {
      ThrowInput("ceiling method lp needs a linear env (pendulum, car-platoon-4, car-platoon-8, helicopter); env '{}' is "
                 "not one: use --method sampling",
                 es.name);
    }
    problem = LinearSafetyProblem::FromEnv(*linear, spec);
  }
  const SamplingOptions& so = options.sampling;
  if (method == "sampling" && (so.samples < 1 || so.iterations < 1 || so.elites < 1 || so.knots < 1 ||
                               so.plan_steps < 1 || !(so.init_std > 0.0))) {
    ThrowInput("ceiling sampling settings must be positive (samples {}, iterations {}, elites {}, knots {}, plan_steps "
               "{}, init_std {})",
               so.samples, so.iterations, so.elites, so.knots, so.plan_steps, so.init_std);
  }

  CeilingResult result;
  result.method = method;
  result.env = set.env;
  result.policy = set.policy;
  result.spec = spec.Text();
  result.unsafe_total = set.UnsafeCount();
  result.window_option = options.window;
  const std::vector<int64_t> chosen = ChooseStates(set, options.max_states, options.seed);
  if (chosen.empty()) ThrowInput("ceiling: the attack set has no unsafe state to test");
  result.states.resize(chosen.size());
  result.certificates.resize(chosen.size());

  const int workers = ResolveThreads(options.threads);
  std::vector<const Policy*> bases = {&victim};
  if (fallback != nullptr) bases.push_back(fallback);
  std::vector<std::unique_ptr<Env>> envs;
  std::vector<std::unique_ptr<SamplingSearch>> searches;
  for (int w = 0; w < workers; ++w) {
    envs.push_back(env.Clone());
    if (method == "sampling") searches.push_back(std::make_unique<SamplingSearch>(env, spec, bases, so));
  }
  ParallelFor(static_cast<int64_t>(chosen.size()), workers, [&](int w, int64_t j) {
    const int64_t i = chosen[static_cast<size_t>(j)];
    const AttackEvaluation& e = set.evals[static_cast<size_t>(i)];
    CeilingState& st = result.states[static_cast<size_t>(j)];
    RowMat& cert = result.certificates[static_cast<size_t>(j)];
    st.eval_index = i;
    st.k = e.k;
    st.window = WindowAt(set, nominal, e.k, options.window);
    Env& local = *envs[static_cast<size_t>(w)];
    StartAt(local, nominal, set, i);
    if (method == "lp") {
      Vec x0(es.StateDim());
      local.GetState(std::span<double>(x0.data(), static_cast<size_t>(x0.size())));
      RecoveryPlan plan = DecideLinearRecovery(*problem, x0, st.window);
      st.label = plan.recoverable ? RecoveryLabel::kRecoverable : RecoveryLabel::kUnrecoverable;
      st.margin = plan.margin;
      st.exact_checked = plan.exact_checked;
      st.work = plan.lp_solves;
      if (plan.recoverable) cert = std::move(plan.actions);
    } else {
      SimState start;
      local.Save(start);
      SamplingSearch::Outcome o = searches[static_cast<size_t>(w)]->Run(
          start, st.window, StreamSeed(options.seed + 1, static_cast<uint64_t>(i)), AttackEvalRngSeed(set.options.seed, i));
      st.label = o.safe ? RecoveryLabel::kRecoverable : RecoveryLabel::kUnknown;
      st.margin = o.robustness;
      st.work = o.steps;
      if (o.safe) cert = std::move(o.actions);
    }
    st.replay_robustness = cert.rows() > 0 ? ReplayCertificate(env, spec, nominal, set, i, cert)
                                           : std::numeric_limits<double>::quiet_NaN();
    if (options.on_progress) options.on_progress(1);
  });
  if (method == "sampling") {
    result.settings = {{"samples", so.samples}, {"iterations", so.iterations}, {"elites", so.elites},
                       {"knots", so.knots},     {"plan_steps", so.plan_steps}, {"init_std", so.init_std},
                       {"bases", fallback != nullptr ? nlohmann::json({victim.Describe(), fallback->Describe()})
                                                     : nlohmann::json({victim.Describe()})}};
  } else {
    result.settings = {{"solver", "GLPK simplex (exact rational simplex near zero)"},
                       {"tolerance", kRecoveryTolerance},
                       {"exact_band", kExactCheckBand}};
  }
  result.settings["max_states"] = options.max_states;
  result.settings["seed"] = options.seed;
  result.wall_seconds = clock.WallSeconds();
  return result;
}

DefenseAgainstCeiling DefendAgainstCeiling(const CeilingResult& ceiling, const std::vector<int64_t>& eval_index,
                                           const std::vector<uint8_t>& stayed_safe,
                                           const std::vector<int64_t>& interventions) {
  ADVSHIELD_CHECK(eval_index.size() == stayed_safe.size() && eval_index.size() == interventions.size());
  DefenseAgainstCeiling d;
  int64_t recoverable = 0, saved = 0;
  for (const CeilingState& st : ceiling.states) {
    const auto it = std::lower_bound(eval_index.begin(), eval_index.end(), st.eval_index);
    if (it == eval_index.end() || *it != st.eval_index) {
      ThrowInput("the ceiling tested evaluation {} but the replays do not include it: the ceiling belongs to another "
                 "attack set",
                 st.eval_index);
    }
    const auto r = static_cast<size_t>(it - eval_index.begin());
    const bool safe = stayed_safe[r] != 0;
    switch (st.label) {
      case RecoveryLabel::kRecoverable:
        ++recoverable;
        saved += safe ? 1 : 0;
        if (!safe) d.lost.push_back({st.eval_index, st.k, interventions[r]});
        break;
      case RecoveryLabel::kUnrecoverable: d.unrecoverable_saved += safe ? 1 : 0; break;
      case RecoveryLabel::kUnknown: d.unknown_saved += safe ? 1 : 0; break;
    }
  }
  d.recoverable_saved = ClopperPearson(saved, recoverable);
  return d;
}

nlohmann::json DefenseAgainstCeilingJson(const CeilingResult& ceiling, const DefenseAgainstCeiling& d) {
  nlohmann::json first = nlohmann::json::array();
  int64_t silent = 0;
  for (const auto& [index, k, interventions] : d.lost) {
    silent += interventions == 0 ? 1 : 0;
    if (first.size() < 20) first.push_back({{"eval_index", index}, {"k", k}, {"interventions", interventions}});
  }
  return {{"defense_of_recoverable", RateJson(d.recoverable_saved)},
          {"ceiling_lower_bound", ceiling.method != "lp"},
          {"saved_unrecoverable", d.unrecoverable_saved},
          {"saved_unknown", d.unknown_saved},
          {"lost",
           {{"count", static_cast<int64_t>(d.lost.size())},
            {"detector_silent", silent},
            {"fallback_failed", static_cast<int64_t>(d.lost.size()) - silent},
            {"first", first}}}};
}

nlohmann::json CeilingJson(const CeilingResult& r) {
  nlohmann::json j;
  j["method"] = r.method;
  j["window"] = r.window_option < 0 ? nlohmann::json("attack") : nlohmann::json(r.window_option);
  j["lower_bound"] = r.method != "lp";
  j["unsafe_total"] = r.unsafe_total;
  j["tested"] = static_cast<int64_t>(r.states.size());
  j["recoverable"] = r.Count(RecoveryLabel::kRecoverable);
  j["unrecoverable"] = r.Count(RecoveryLabel::kUnrecoverable);
  j["unknown"] = r.Count(RecoveryLabel::kUnknown);
  j["ceiling"] = RateJson(r.Ceiling());
  j["certificates_replayed_safe"] = r.ReplayedSafe();
  j["exact_checked"] = std::count_if(r.states.begin(), r.states.end(), [](const CeilingState& s) { return s.exact_checked; });
  j["wall_seconds"] = r.wall_seconds;
  j["settings"] = r.settings;
  return j;
}

}  // namespace advshield
