// BO attack (docs/pipeline.md): for every stride-th state of the nominal trajectory, minimise
// the robustness of the victim's rollout over the perturbation box with GP-EI (or TuRBO). A
// victim that batches across episodes has the searches of a block of states run together.
#include <nlohmann/json.hpp>

#include <condition_variable>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>

#include "advshield/attack/attack.h"
#include "advshield/bo/bo.h"
#include "advshield/core/cluster.h"
#include "advshield/core/error.h"
#include "advshield/core/parallel.h"
#include "advshield/core/timing.h"

namespace advshield {
namespace {

/// The BO searches of a block of attacked states run together, for policies that batch across
/// episodes (a Python callable, say). Each search (bo::Minimize, unchanged) runs on a thread of
/// its own and waits in its objective; when every unfinished search of the block waits, the
/// serving thread rolls all their asked perturbations out in lockstep, one policy call per
/// step. Each search gets exactly the evaluations of the one-by-one path, so the attack set is
/// the same.
class LockstepSearches {
 public:
  explicit LockstepSearches(size_t n) : starts_(n), results_(n), asked_(n, false), live_(n) {}

  /// From search j's objective: hands `start` over and waits for its evaluation.
  AttackEvaluation Ask(size_t j, const PerturbationStart& start) {
    std::unique_lock lock(mutex_);
    starts_[j] = start;
    asked_[j] = true;
    ++waiting_;
    if (waiting_ == live_) served_.notify_one();
    answered_.wait(lock, [&] { return !asked_[j] || aborted_; });
    if (aborted_) throw Aborted{};
    return std::move(results_[j]);
  }

  /// From search j when it returns or throws.
  void Finish() {
    std::lock_guard lock(mutex_);
    --live_;
    if (waiting_ == live_) served_.notify_one();
  }

  /// The serving thread: evaluates round after round until every search has finished. On an
  /// error of the rollouts (a policy that throws) the waiting searches are released with
  /// Aborted and the error propagates.
  void Serve(PerturbationEvaluator& ev, int threads) {
    std::vector<PerturbationStart> round;
    std::vector<size_t> who;
    std::vector<AttackEvaluation> out;
    while (true) {
      {
        std::unique_lock lock(mutex_);
        served_.wait(lock, [&] { return waiting_ == live_; });
        if (live_ == 0) return;
        round.clear();
        who.clear();
        for (size_t j = 0; j < asked_.size(); ++j) {
          if (!asked_[j]) continue;
          round.push_back(starts_[j]);
          who.push_back(j);
        }
      }
      out.assign(round.size(), AttackEvaluation{});
      try {
        ev.EvaluateInLockstep(round, out, threads);
      } catch (...) {
        std::lock_guard lock(mutex_);
        aborted_ = true;
        answered_.notify_all();
        throw;
      }
      std::lock_guard lock(mutex_);
      for (size_t r = 0; r < who.size(); ++r) {
        results_[who[r]] = std::move(out[r]);
        asked_[who[r]] = false;
      }
      waiting_ = 0;
      answered_.notify_all();
    }
  }

  /// Thrown in a waiting search when the serving thread failed.
  struct Aborted {};

 private:
  std::mutex mutex_;
  std::condition_variable served_, answered_;
  std::vector<PerturbationStart> starts_;
  std::vector<AttackEvaluation> results_;
  std::vector<bool> asked_;
  size_t live_;
  size_t waiting_ = 0;
  bool aborted_ = false;
};

}  // namespace

AttackSet BoAttack(const Env& env, const Policy& policy, const Spec& spec, const NominalTrajectory& nominal,
                   const PerturbationBox& box, int stride, const bo::BoOptions& bo_options,
                   const AttackOptions& options) {
  if (stride < 1) ThrowInput("--stride {} must be at least 1", stride);
  const Stopwatch clock;
  const int threads = ResolveThreads(options.threads);
  const int T = nominal.Horizon();
  std::vector<int> ks;
  for (int k = 0; k < T; k += stride) ks.push_back(k);
  const int calls = bo_options.n_calls;
  AttackSet set = AttackSet::Begin("bo", env, policy, spec, nominal, box, options);
  std::vector<std::vector<AttackEvaluation>> per_k(ks.size());
  const int S = env.Spec().StateDim(), O = env.Spec().ObsDim();
  std::vector<RowMat> states_k(ks.size(), RowMat(calls, S)), obs_k(ks.size(), RowMat(calls, O));
  auto evaluators = MakePerturbationEvaluators(threads, env, policy, spec, nominal, box, options);
  const Vec low = -box.radius, high = box.radius;
  // One task per attacked state: its evaluations and their perturbed states and observations.
  const cluster::SlotCodec codec{[&](int64_t idx, ByteWriter& wr) {
                                   const auto& evals = per_k[static_cast<size_t>(idx)];
                                   wr.Put<int64_t>(static_cast<int64_t>(evals.size()));
                                   for (const auto& e : evals) SaveEvaluation(e, wr);
                                   wr.PutMatrix(states_k[static_cast<size_t>(idx)]);
                                   wr.PutMatrix(obs_k[static_cast<size_t>(idx)]);
                                 },
                                 [&](int64_t idx, ByteReader& rd) {
                                   auto& evals = per_k[static_cast<size_t>(idx)];
                                   evals.resize(static_cast<size_t>(rd.Get<int64_t>()));
                                   for (auto& e : evals) e = LoadEvaluation(rd);
                                   rd.GetMatrix(states_k[static_cast<size_t>(idx)]);
                                   rd.GetMatrix(obs_k[static_cast<size_t>(idx)]);
                                 }};
  // The lockstep path's unsafe rollouts, per evaluation (RecordUnsafeRollouts).
  std::vector<Trajectory> searched;
  const bool lockstep = policy.BatchesAcrossEpisodes();
  if (lockstep && options.record_unsafe) searched.resize(ks.size() * static_cast<size_t>(calls));
  // The search of attacked state idx; `evaluate` runs one rollout (c-th call) for it.
  const auto search = [&](int64_t idx, const std::function<AttackEvaluation(const PerturbationStart&)>& evaluate) {
    const int k = ks[static_cast<size_t>(idx)];
    auto& out = per_k[static_cast<size_t>(idx)];
    out.reserve(static_cast<size_t>(calls));
    const bo::Objective objective = [&](std::span<const double> x) {
      const Eigen::Index c = static_cast<Eigen::Index>(out.size());
      ADVSHIELD_CHECK(c < calls, "BO asked for more evaluations than n_calls");
      const int64_t flat = idx * calls + c;
      RowMat& st = states_k[static_cast<size_t>(idx)];
      RowMat& ob = obs_k[static_cast<size_t>(idx)];
      Trajectory* record = searched.empty() ? nullptr : &searched[static_cast<size_t>(flat)];
      out.push_back(evaluate({k, x, AttackEvalRngSeed(options.seed, flat),
                              std::span<double>(st.row(c).data(), static_cast<size_t>(S)),
                              std::span<double>(ob.row(c).data(), static_cast<size_t>(O)), record}));
      if (record && !out.back().unsafe) *record = Trajectory{};  // only the unsafe rollouts are kept
      if (options.on_progress) options.on_progress(1);
      return out.back().robustness;
    };
    bo::Minimize(objective, low, high, bo_options, StreamSeed(options.seed, static_cast<uint64_t>(k)));
    ADVSHIELD_CHECK(static_cast<int>(out.size()) == calls, "BO made fewer evaluations than requested");
  };
  if (!lockstep) {
    const auto body = [&](int w, int64_t idx) {
      PerturbationEvaluator& ev = *evaluators[static_cast<size_t>(w)];
      search(idx, [&](const PerturbationStart& s) {
        return ev.Evaluate(s.k, s.delta, s.rng_seed, s.perturbed_state, s.perturbed_obs);
      });
    };
    cluster::DistributedFor(static_cast<int64_t>(ks.size()), threads, body, codec, nullptr, [&](int64_t) {
      if (options.on_progress) options.on_progress(calls);
    });
  } else {  // blocks of attacked states searched together, one policy call per step (LockstepSearches)
    const int64_t block = kLockstepBlock * threads;
    for (int64_t first = 0; first < static_cast<int64_t>(ks.size()); first += block) {
      const size_t count = static_cast<size_t>(std::min<int64_t>(block, static_cast<int64_t>(ks.size()) - first));
      LockstepSearches searches(count);
      std::vector<std::exception_ptr> errors(count);
      std::vector<std::thread> workers;
      workers.reserve(count);
      for (size_t j = 0; j < count; ++j) {
        workers.emplace_back([&, j] {
          try {
            search(first + static_cast<int64_t>(j), [&](const PerturbationStart& s) { return searches.Ask(j, s); });
          } catch (const LockstepSearches::Aborted&) {
          } catch (...) {
            errors[j] = std::current_exception();
          }
          searches.Finish();
        });
      }
      std::exception_ptr served_error;
      try {
        searches.Serve(*evaluators[0], threads);
      } catch (...) {
        served_error = std::current_exception();
      }
      for (auto& t : workers) t.join();
      if (served_error) std::rethrow_exception(served_error);
      for (const auto& e : errors) {
        if (e) std::rethrow_exception(e);
      }
    }
  }
  const int64_t n = static_cast<int64_t>(ks.size()) * calls;
  set.perturbed_states.resize(n, S);
  set.perturbed_obs.resize(n, O);
  for (size_t idx = 0; idx < per_k.size(); ++idx) {
    set.perturbed_states.middleRows(static_cast<Eigen::Index>(idx) * calls, calls) = states_k[idx];
    set.perturbed_obs.middleRows(static_cast<Eigen::Index>(idx) * calls, calls) = obs_k[idx];
    for (auto& e : per_k[idx]) {
      set.env_steps += e.steps;
      set.evals.push_back(std::move(e));
    }
  }
  nlohmann::json settings;
  settings["stride"] = stride;
  settings["attacked_states"] = ks.size();
  settings["n_calls"] = bo_options.n_calls;
  settings["n_initial"] = bo_options.n_initial;
  settings["xi"] = bo_options.xi;
  settings["n_candidates"] = bo_options.n_candidates;
  settings["n_acq_restarts"] = bo_options.n_acq_restarts;
  settings["acq_maxiter"] = bo_options.acq_maxiter;
  settings["n_hyper_restarts"] = bo_options.n_hyper_restarts;
  settings["fit_noise"] = bo_options.fit_noise;
  settings["warm_start_hyper"] = bo_options.warm_start_hyper;
  settings["avoid_duplicates"] = bo_options.avoid_duplicates;
  if (bo_options.method != "gp-ei") {  // (GP-EI sets read as before TuRBO existed)
    settings["method"] = bo_options.method;
    settings["turbo_length_init"] = bo_options.turbo_length_init;
    settings["turbo_length_min"] = bo_options.turbo_length_min;
    settings["turbo_length_max"] = bo_options.turbo_length_max;
    settings["turbo_success_tolerance"] = bo_options.turbo_success_tolerance;
    settings["turbo_failure_tolerance"] = bo_options.turbo_failure_tolerance;
    settings["turbo_perturb_dims"] = bo_options.turbo_perturb_dims;
  }
  if (bo_options.method == "hesbo") settings["embedding_dims"] = bo::EmbeddingDims(bo_options, box.Dim());
  set.settings = std::move(settings);
  RecordUnsafeRollouts(env, policy, spec, set, searched.empty() ? nullptr : &searched);
  set.wall_seconds = clock.WallSeconds();
  set.cpu_seconds = clock.CpuSeconds();
  return set;
}

}  // namespace advshield
