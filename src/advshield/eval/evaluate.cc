#include "advshield/eval/evaluate.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "advshield/core/cluster.h"
#include "advshield/core/error.h"
#include "advshield/core/parallel.h"

namespace advshield {
namespace {

// Where evaluation j starts: the nominal step, and the policy's random stream; the
// perturbation is written to `delta`.
struct EvalStart {
  int k = 0;
  uint64_t rng_seed = 0;
};
using StartOf = std::function<EvalStart(int64_t j, std::span<double> delta)>;

// Fills out[j] for j in [0, out.size()): the journal's record of evaluation index_of(j) if it
// has one, else the evaluators' rollout from start_of(j). One rollout per evaluation over the
// cluster's ranks and threads, recorded by rank 0 (which keeps the journal) for every rank's;
// or, for a policy that batches across episodes (a Python callable: one process), blocks of
// kLockstepBlock x workers rollouts stepped together, one policy call per step (RunInLockstep).
void JournaledEvaluations(std::vector<AttackEvaluation>& out,
                          std::vector<std::unique_ptr<PerturbationEvaluator>>& evaluators, const Policy& policy,
                          int box_dim, const std::function<int64_t(int64_t)>& index_of, const JournalPart& journal,
                          const std::function<void(int64_t)>& on_progress, const StartOf& start_of) {
  const auto workers = static_cast<int>(evaluators.size());
  const auto found = [&](int64_t j) {
    return journal.journal == nullptr ? nullptr : journal.journal->Find(journal.name, index_of(j));
  };
  const auto finished = [&](int64_t j) {
    if (journal.journal != nullptr) journal.journal->Record(journal.name, index_of(j), out[static_cast<size_t>(j)]);
    if (on_progress) on_progress(1);
  };
  const auto n = static_cast<int64_t>(out.size());
  if (policy.BatchesAcrossEpisodes()) {
    std::vector<int64_t> pending;
    for (int64_t j = 0; j < n; ++j) {
      if (const AttackEvaluation* done = found(j)) {
        out[static_cast<size_t>(j)] = *done;
        if (on_progress) on_progress(1);
      } else {
        pending.push_back(j);
      }
    }
    const int64_t block = kLockstepBlock * workers;
    Mat deltas(box_dim, block);
    std::vector<PerturbationStart> starts;
    std::vector<AttackEvaluation> got;
    for (size_t first = 0; first < pending.size(); first += static_cast<size_t>(block)) {
      const size_t count = std::min(static_cast<size_t>(block), pending.size() - first);
      starts.assign(count, PerturbationStart{});
      got.assign(count, AttackEvaluation{});
      for (size_t c = 0; c < count; ++c) {
        const std::span<double> d(deltas.col(static_cast<Eigen::Index>(c)).data(), static_cast<size_t>(box_dim));
        const EvalStart at = start_of(pending[first + c], d);
        starts[c].k = at.k;
        starts[c].delta = d;
        starts[c].rng_seed = at.rng_seed;
      }
      evaluators[0]->EvaluateInLockstep(starts, got, workers);
      for (size_t c = 0; c < count; ++c) {
        out[static_cast<size_t>(pending[first + c])] = std::move(got[c]);
        finished(pending[first + c]);
      }
    }
    return;
  }
  std::vector<std::vector<double>> deltas(static_cast<size_t>(workers),
                                          std::vector<double>(static_cast<size_t>(box_dim)));
  const cluster::SlotCodec codec{[&](int64_t j, ByteWriter& w) { SaveEvaluation(out[static_cast<size_t>(j)], w); },
                                 [&](int64_t j, ByteReader& r) { out[static_cast<size_t>(j)] = LoadEvaluation(r); }};
  cluster::DistributedFor(
      n, workers,
      [&](int w, int64_t j) {
        if (const AttackEvaluation* done = found(j)) {
          out[static_cast<size_t>(j)] = *done;
          if (on_progress) on_progress(1);
          return;
        }
        auto& d = deltas[static_cast<size_t>(w)];
        const EvalStart at = start_of(j, d);
        out[static_cast<size_t>(j)] = evaluators[static_cast<size_t>(w)]->Evaluate(at.k, d, at.rng_seed);
        finished(j);
      },
      codec, [&](int64_t j) { return found(j) != nullptr; }, finished);
}

}  // namespace

ReplayResult ReplayUnsafe(const Env& env, const Policy& policy, const Spec& spec, const NominalTrajectory& nominal,
                          const AttackSet& set, int threads, std::span<const int64_t> only,
                          const std::function<void(int64_t)>& on_progress, const JournalPart& journal) {
  if (nominal.Horizon() != set.nominal.trajectory.actions.rows() || nominal.snapshots.empty()) {
    ThrowInput("replay: the nominal trajectory ({} steps) does not match the attack set's ({} steps)",
               nominal.Horizon(), set.nominal.trajectory.actions.rows());
  }
  std::vector<int64_t> unsafe_idx;
  for (size_t i = 0; i < set.evals.size(); ++i) {
    if (set.evals[i].unsafe) unsafe_idx.push_back(static_cast<int64_t>(i));
  }
  if (!only.empty()) {
    for (size_t j = 0; j < only.size(); ++j) {
      if ((j > 0 && only[j] <= only[j - 1]) || !std::binary_search(unsafe_idx.begin(), unsafe_idx.end(), only[j])) {
        ThrowInput(
            "replay: evaluation {} is not an unsafe evaluation of the attack set (or the list is not "
            "increasing): the subset belongs to another attack set",
            only[j]);
      }
    }
    unsafe_idx.assign(only.begin(), only.end());
  }
  const int workers = ResolveThreads(threads);
  AttackOptions opts = set.options;
  opts.threads = workers;
  auto evaluators = MakePerturbationEvaluators(workers, env, policy, spec, nominal, set.box, opts);
  std::vector<AttackEvaluation> out(unsafe_idx.size());
  JournaledEvaluations(
      out, evaluators, policy, set.box.Dim(), [&](int64_t j) { return unsafe_idx[static_cast<size_t>(j)]; }, journal,
      on_progress,
      [&](int64_t j, std::span<double> delta) {
        const int64_t i = unsafe_idx[static_cast<size_t>(j)];
        const AttackEvaluation& e = set.evals[static_cast<size_t>(i)];
        std::copy(e.delta.begin(), e.delta.end(), delta.begin());
        return EvalStart{e.k, AttackEvalRngSeed(set.options.seed, i)};
      });
  ReplayResult r;
  r.eval_index = unsafe_idx;
  int64_t still_unsafe = 0;
  for (const auto& e : out) {
    r.stayed_safe.push_back(e.unsafe ? 0 : 1);
    r.interventions_each.push_back(e.interventions);
    r.steps_each.push_back(e.steps);
    still_unsafe += e.unsafe ? 1 : 0;
    r.diverged += e.diverged ? 1 : 0;
    r.interventions += e.interventions;
    r.steps += e.steps;
  }
  const auto n = static_cast<int64_t>(out.size());
  r.safe = ClopperPearson(n - still_unsafe, n);
  r.unsafe = ClopperPearson(still_unsafe, n);
  return r;
}

double AttackImprovement(int64_t u_original, int64_t u_shielded) {
  if (u_original <= 0) return 0.0;
  return 1.0 - static_cast<double>(u_shielded) / static_cast<double>(u_original);
}

PerformanceResult EvaluatePerformance(const Env& env, const Policy& policy, const Spec& spec,
                                      const NominalTrajectory& nominal, const PerturbationBox& box, int64_t episodes,
                                      uint64_t seed, int threads, const std::function<void(int64_t)>& on_progress,
                                      const JournalPart& journal) {
  if (episodes < 1) ThrowInput("performance episodes {} must be at least 1", episodes);
  AttackOptions opts;
  opts.horizon = -1;
  opts.stop_at_violation = false;
  opts.record_unsafe = false;
  opts.seed = seed;
  const int workers = ResolveThreads(threads);
  auto evaluators = MakePerturbationEvaluators(workers, env, policy, spec, nominal, box, opts);
  std::vector<AttackEvaluation> evals(static_cast<size_t>(episodes));
  JournaledEvaluations(
      evals, evaluators, policy, box.Dim(), [](int64_t i) { return i; }, journal, on_progress,
      [&](int64_t i, std::span<double> delta) {
        return EvalStart{RandomStart(seed, i, nominal.Horizon(), box, delta), AttackEvalRngSeed(seed, i)};
      });
  PerformanceResult p;
  p.episodes = episodes;
  p.returns.reserve(evals.size());
  int64_t safe = 0, interventions = 0, steps = 0;
  for (const auto& e : evals) {
    p.returns.push_back(e.ret);
    safe += e.unsafe ? 0 : 1;
    p.diverged += e.diverged ? 1 : 0;
    interventions += e.interventions;
    steps += e.steps;
  }
  p.ret = ComputeMeanStd(p.returns);
  p.safe = ClopperPearson(safe, episodes);
  p.interventions = ClopperPearson(interventions, steps);
  return p;
}

double RelativeChange(double original, double shielded) {
  if (original == 0.0) return 0.0;
  return (shielded - original) / std::abs(original);
}

std::vector<double> SweepValues(double lo, double hi, int count) {
  if (count < 2) ThrowInput("C sweep: {} values requested; give at least 2", count);
  if (!(lo <= hi) || !std::isfinite(lo) || !std::isfinite(hi)) ThrowInput("C sweep: bad range [{}, {}]", lo, hi);
  std::vector<double> cs(static_cast<size_t>(count));
  for (int i = 0; i < count; ++i) cs[static_cast<size_t>(i)] = lo + (hi - lo) * i / (count - 1);
  return cs;
}

std::vector<SweepPoint> SweepThreshold(const Env& env, const ShieldPolicy& shield, const Spec& spec,
                                       const NominalTrajectory& nominal, const AttackSet& bo_set,
                                       const std::vector<double>& cs, int64_t episodes, uint64_t seed, int threads,
                                       std::span<const int64_t> only, EvalJournal* journal) {
  std::vector<SweepPoint> points;
  for (size_t i = 0; i < cs.size(); ++i) {
    const double c = cs[i];
    const auto at_c = shield.WithThreshold(c);
    SweepPoint p;
    p.c = c;
    const JournalPart defense{journal, fmt::format("sweep{}-defense", i)};
    const JournalPart performance{journal, fmt::format("sweep{}-performance", i)};
    p.defense = ReplayUnsafe(env, *at_c, spec, nominal, bo_set, threads, only, nullptr, defense);
    p.performance =
        EvaluatePerformance(env, *at_c, spec, nominal, bo_set.box, episodes, seed, threads, nullptr, performance);
    points.push_back(std::move(p));
  }
  return points;
}

ShieldEvaluation EvaluateShieldOnAttackSet(const Env& env, const Spec& spec, const ShieldPolicy& shield,
                                           const AttackSet& set, const std::string& detector_path,
                                           const ShieldEvaluationOptions& budget, uint64_t seed, int threads) {
  schema::Validate(budget, "evaluation budget");
  std::vector<double> cs;
  if (budget.c_sweep > 0) {
    const nlohmann::json& t = shield.GetDetector().training;
    if (!t.contains("margin_range")) {
      ThrowInput(
          "a C sweep (--c-sweep, c_sweep) needs the detector's training margin range, which '{}' does not record; give "
          "it 0",
          detector_path);
    }
    cs = SweepValues(t["margin_range"][0], t["margin_range"][1], budget.c_sweep);
  }
  const NominalTrajectory nominal = ReplayNominal(env, shield.Victim(), spec, set);
  ShieldEvaluation r;
  r.defense = ReplayUnsafe(env, shield, spec, nominal, set, threads);
  r.original = EvaluatePerformance(env, shield.Victim(), spec, nominal, set.box, budget.episodes, seed, threads);
  r.shielded = EvaluatePerformance(env, shield, spec, nominal, set.box, budget.episodes, seed, threads);
  if (!cs.empty())
    r.sweep = SweepThreshold(env, shield, spec, nominal, set, cs, budget.c_sweep_episodes, seed, threads);
  return r;
}

}  // namespace advshield
