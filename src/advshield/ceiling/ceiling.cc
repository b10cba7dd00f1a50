#include "advshield/ceiling/ceiling.h"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>

#include "advshield/attack/attack.h"
#include "advshield/ceiling/linear_recovery.h"
#include "advshield/core/cluster.h"
#include "advshield/core/error.h"
#include "advshield/core/parallel.h"
#include "advshield/core/rng.h"
#include "advshield/core/timing.h"
#include "advshield/envs/classic/linear_env.h"
#include "advshield/eval/eval_json.h"
#include "advshield/io/json_schema.h"
#include "advshield/rollout/rollout.h"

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

std::vector<int64_t> ChooseStates(const AttackSet& set, int64_t max_states, uint64_t seed) {
  std::vector<int64_t> unsafe;
  for (size_t i = 0; i < set.evals.size(); ++i) {
    if (set.evals[i].unsafe) unsafe.push_back(static_cast<int64_t>(i));
  }
  if (max_states > 0 && static_cast<int64_t>(unsafe.size()) > max_states) {
    Rng rng(StreamSeed(seed, 0));
    for (int64_t a = 0; a < max_states; ++a) {  // partial Fisher-Yates
      const auto b =
          a + static_cast<int64_t>(rng.Below(static_cast<uint64_t>(static_cast<int64_t>(unsafe.size()) - a)));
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
    case RecoveryLabel::kUnrecoverable:
      return "unrecoverable";
    case RecoveryLabel::kRecoverable:
      return "recoverable";
    case RecoveryLabel::kUnknown:
      return "unknown";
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
    ThrowInput("ceiling window {} must be -1 (the attack's own) or in [1, {}] (the horizon of env '{}')",
               options.window, es.horizon, es.name);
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
      ThrowInput(
          "ceiling method lp needs a linear env (pendulum, car-platoon-4, car-platoon-8, helicopter); env '{}' is "
          "not one: use --method sampling",
          es.name);
    }
    problem = LinearSafetyProblem::FromEnv(*linear, spec);
  }
  const SamplingOptions& so = options.sampling;
  if (method == "sampling") CheckSamplingOptions(so, "ceiling sampling");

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
  result.plans.resize(chosen.size());

  const int workers = ResolveThreads(options.threads);
  std::vector<const Policy*> bases = {&victim};
  if (fallback != nullptr) bases.push_back(fallback);
  std::vector<std::unique_ptr<Env>> envs;
  std::vector<std::unique_ptr<OffsetSearch>> searches;
  for (int w = 0; w < workers; ++w) {
    envs.push_back(env.Clone());
    if (method == "sampling") searches.push_back(std::make_unique<OffsetSearch>(env, spec, bases, so));
  }
  // One task per tested state: its label and certificate.
  const cluster::SlotCodec codec{[&](int64_t j, ByteWriter& wr) {
                                   wr.Put(result.states[static_cast<size_t>(j)]);
                                   wr.PutMatrix(result.certificates[static_cast<size_t>(j)]);
                                   wr.PutMatrix(result.plans[static_cast<size_t>(j)]);
                                 },
                                 [&](int64_t j, ByteReader& rd) {
                                   result.states[static_cast<size_t>(j)] = rd.Get<CeilingState>();
                                   rd.GetMatrix(result.certificates[static_cast<size_t>(j)]);
                                   rd.GetMatrix(result.plans[static_cast<size_t>(j)]);
                                 }};
  std::atomic<int64_t> resumed = 0;  // states taken from the journal (by any worker)
  const auto recorded = [&](int64_t j) {
    return options.journal == nullptr ? nullptr : options.journal->Find(chosen[static_cast<size_t>(j)]);
  };
  const auto record = [&](int64_t j) {
    if (options.journal == nullptr) return;
    std::string bytes;
    ByteWriter writer(bytes);
    codec.save(j, writer);
    options.journal->Record(chosen[static_cast<size_t>(j)], bytes);
  };
  const auto test_state = [&](int w, int64_t j) {
    if (const std::string* bytes = recorded(j)) {
      ByteReader reader(*bytes);
      codec.load(j, reader);
      ++resumed;
      if (options.on_progress) options.on_progress(1);
      return;
    }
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
      // The first safe sequence found is a certificate.
      const OffsetSearch::Outcome& o = searches[static_cast<size_t>(w)]->Run(
          start, st.window, StreamSeed(options.seed + 1, static_cast<uint64_t>(i)),
          AttackEvalRngSeed(set.options.seed, i), 0.0);
      st.label = o.stopped ? RecoveryLabel::kRecoverable : RecoveryLabel::kUnknown;
      st.margin = o.robustness;
      st.work = o.steps;
      if (o.stopped) {
        cert = o.actions;
        result.plans[static_cast<size_t>(j)] = o.offsets;
        st.plan_base = o.base;
      }
    }
    st.replay_robustness = cert.rows() > 0 ? ReplayCertificate(env, spec, nominal, set, i, cert)
                                           : std::numeric_limits<double>::quiet_NaN();
    if (cluster::IsRoot()) record(j);
    if (options.on_progress) options.on_progress(1);
  };
  cluster::DistributedFor(
      static_cast<int64_t>(chosen.size()), workers, test_state, codec,
      [&](int64_t j) { return recorded(j) != nullptr; },
      [&](int64_t j) {
        record(j);
        if (options.on_progress) options.on_progress(1);
      });
  result.obs.resize(static_cast<Eigen::Index>(chosen.size()), set.perturbed_obs.cols());
  const std::unique_ptr<Env> local = env.Clone();
  SimState start;
  for (size_t j = 0; j < chosen.size(); ++j) {
    result.obs.row(static_cast<Eigen::Index>(j)) = set.perturbed_obs.row(chosen[j]);
    StartAt(*local, nominal, set, chosen[j]);
    local->Save(start);
    if (j == 0)
      result.starts.resize(static_cast<Eigen::Index>(chosen.size()), static_cast<Eigen::Index>(start.data.size()));
    ADVSHIELD_CHECK(static_cast<Eigen::Index>(start.data.size()) == result.starts.cols());
    result.starts.row(static_cast<Eigen::Index>(j)) =
        Eigen::Map<const Eigen::RowVectorXd>(start.data.data(), result.starts.cols());
  }
  if (method == "sampling") {
    result.settings = schema::ToJson(so);
    result.settings["bases"] = fallback != nullptr ? nlohmann::json({victim.Describe(), fallback->Describe()})
                                                   : nlohmann::json({victim.Describe()});
  } else {
    result.settings = {{"solver", "GLPK simplex (exact rational simplex near zero)"},
                       {"tolerance", kRecoveryTolerance},
                       {"exact_band", kExactCheckBand}};
  }
  result.settings["max_states"] = options.max_states;
  result.settings["seed"] = options.seed;
  result.wall_seconds = clock.WallSeconds();
  result.resumed_states = resumed;
  return result;
}

void CheckCeilingOfAttackSet(const CeilingResult& ceiling, const std::string& ceiling_path, const AttackSet& set,
                             const std::string& set_path) {
  if (ceiling.env != set.env) {
    ThrowInput("{} is a ceiling on env '{}' but the attack set {} is of env '{}': give the ceiling of this attack set",
               ceiling_path, ceiling.env, set_path, set.env);
  }
  const auto evaluations = static_cast<int64_t>(set.evals.size());
  const bool same_obs_dim = ceiling.obs.cols() == set.perturbed_obs.cols();
  for (size_t s = 0; s < ceiling.states.size(); ++s) {
    const int64_t e = ceiling.states[s].eval_index;
    if (e < 0 || e >= evaluations || !same_obs_dim ||
        ceiling.obs.row(static_cast<Eigen::Index>(s)) != set.perturbed_obs.row(static_cast<Eigen::Index>(e))) {
      ThrowInput(
          "{} tested evaluation {}, which is not the same state in the attack set {} ({} evaluations): the ceiling "
          "belongs to another attack set (advshield ceiling --attack {} makes this one's)",
          ceiling_path, e, set_path, evaluations, set_path);
    }
  }
}

DefenseAgainstCeiling DefendAgainstCeiling(const CeilingResult& ceiling, const std::vector<int64_t>& eval_index,
                                           const std::vector<uint8_t>& stayed_safe,
                                           const std::vector<int64_t>& interventions, const std::vector<int64_t>& steps,
                                           bool recoverable_only) {
  ADVSHIELD_CHECK(eval_index.size() == stayed_safe.size() && eval_index.size() == interventions.size() &&
                  eval_index.size() == steps.size());
  DefenseAgainstCeiling d;
  if (recoverable_only) d.unrecoverable_saved = d.unknown_saved = std::nullopt;
  int64_t recoverable = 0, saved = 0;
  for (const CeilingState& st : ceiling.states) {
    if (recoverable_only && st.label != RecoveryLabel::kRecoverable) continue;
    const auto it = std::lower_bound(eval_index.begin(), eval_index.end(), st.eval_index);
    if (it == eval_index.end() || *it != st.eval_index) {
      ThrowInput(
          "the ceiling tested evaluation {} but the replays do not include it: the ceiling belongs to another "
          "attack set",
          st.eval_index);
    }
    const auto r = static_cast<size_t>(it - eval_index.begin());
    const bool safe = stayed_safe[r] != 0;
    switch (st.label) {
      case RecoveryLabel::kRecoverable:
        ++recoverable;
        saved += safe ? 1 : 0;
        if (!safe) d.lost.push_back({st.eval_index, st.k, st.margin, interventions[r], steps[r]});
        break;
      case RecoveryLabel::kUnrecoverable:
        *d.unrecoverable_saved += safe ? 1 : 0;
        break;
      case RecoveryLabel::kUnknown:
        *d.unknown_saved += safe ? 1 : 0;
        break;
    }
  }
  d.recoverable_saved = ClopperPearson(saved, recoverable);
  return d;
}

nlohmann::json DefenseAgainstCeilingJson(const CeilingResult& ceiling, const DefenseAgainstCeiling& d) {
  nlohmann::json states = nlohmann::json::array();
  int64_t silent = 0, fallback_most = 0;
  for (const DefenseAgainstCeiling::Lost& l : d.lost) {
    silent += l.interventions == 0 ? 1 : 0;
    fallback_most += l.interventions > 0 && 2 * l.interventions >= l.steps ? 1 : 0;
    states.push_back({{"eval_index", l.eval_index},
                      {"k", l.k},
                      {"margin", l.margin},
                      {"interventions", l.interventions},
                      {"steps", l.steps}});
  }
  const auto lost = static_cast<int64_t>(d.lost.size());
  nlohmann::json j = {{"defense_of_recoverable", RateJson(d.recoverable_saved)},
                      {"ceiling_lower_bound", ceiling.method != "lp"},
                      {"lost",
                       {{"count", lost},
                        {"detector_silent", silent},
                        {"fallback_failed", lost - silent},
                        {"fallback_flew_most", fallback_most},
                        {"victim_flew_most", lost - silent - fallback_most},
                        {"states", states}}}};
  // Absent when only the recoverable states were replayed.
  if (d.unrecoverable_saved) j["saved_unrecoverable"] = *d.unrecoverable_saved;
  if (d.unknown_saved) j["saved_unknown"] = *d.unknown_saved;
  return j;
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
  j["exact_checked"] =
      std::count_if(r.states.begin(), r.states.end(), [](const CeilingState& s) { return s.exact_checked; });
  j["wall_seconds"] = r.wall_seconds;
  j["resumed_states"] = r.resumed_states;
  j["settings"] = r.settings;
  return j;
}

CeilingResult CeilingOfAttackSet(const Env& env, const Policy& victim, const Spec& spec, const AttackSet& set,
                                 const std::string& set_name, const CeilingOptions& options, const Policy* fallback) {
  const EnvSpec& es = env.Spec();
  CheckAttackSetEnv(set, set_name, es);
  if (spec.Text() != set.spec) {
    ThrowInput("--spec \"{}\" is not the spec the attack set '{}' was made with (\"{}\"); omit --spec to use the set's",
               spec.Text(), set_name, set.spec);
  }
  CheckPolicyFits(victim, es, victim.Describe());
  if (fallback != nullptr) CheckPolicyFits(*fallback, es, fallback->Describe());
  const NominalTrajectory nominal = ReplayNominal(env, victim, spec, set);
  return ComputeCeiling(env, victim, spec, nominal, set, options, fallback);
}

}  // namespace advshield
