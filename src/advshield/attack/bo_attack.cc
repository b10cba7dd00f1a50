// BO attack (docs/pipeline.md): for every stride-th state of the nominal trajectory, minimise
// the robustness of the victim's rollout over the perturbation box with GP-EI.
#include <nlohmann/json.hpp>

#include "advshield/attack/attack.h"
#include "advshield/bo/bo.h"
#include "advshield/core/cluster.h"
#include "advshield/core/error.h"
#include "advshield/core/parallel.h"
#include "advshield/core/timing.h"

namespace advshield {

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
  const auto body = [&](int w, int64_t idx) {
    const int k = ks[static_cast<size_t>(idx)];
    auto& out = per_k[static_cast<size_t>(idx)];
    out.reserve(static_cast<size_t>(calls));
    PerturbationEvaluator& ev = *evaluators[static_cast<size_t>(w)];
    const bo::Objective objective = [&](std::span<const double> x) {
      const Eigen::Index c = static_cast<Eigen::Index>(out.size());
      ADVSHIELD_CHECK(c < calls, "BO asked for more evaluations than n_calls");
      const int64_t flat = idx * calls + c;
      RowMat& st = states_k[static_cast<size_t>(idx)];
      RowMat& ob = obs_k[static_cast<size_t>(idx)];
      out.push_back(ev.Evaluate(k, x, AttackEvalRngSeed(options.seed, flat),
                                std::span<double>(st.row(c).data(), static_cast<size_t>(S)),
                                std::span<double>(ob.row(c).data(), static_cast<size_t>(O))));
      if (options.on_progress) options.on_progress(1);
      return out.back().robustness;
    };
    bo::Minimize(objective, low, high, bo_options, StreamSeed(options.seed, static_cast<uint64_t>(k)));
    ADVSHIELD_CHECK(static_cast<int>(out.size()) == calls, "BO made fewer evaluations than requested");
  };
  cluster::DistributedFor(static_cast<int64_t>(ks.size()), threads, body, codec, nullptr, [&](int64_t) {
    if (options.on_progress) options.on_progress(calls);
  });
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
  set.extra_json = settings.dump();
  RecordUnsafeRollouts(env, policy, spec, set);
  set.wall_seconds = clock.WallSeconds();
  set.cpu_seconds = clock.CpuSeconds();
  return set;
}

}  // namespace advshield
