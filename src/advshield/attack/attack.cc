#include "advshield/attack/attack.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <optional>

#include "advshield/core/cluster.h"
#include "advshield/core/error.h"
#include "advshield/core/parallel.h"
#include "advshield/core/rng.h"
#include "advshield/core/stats.h"
#include "advshield/core/timing.h"

namespace advshield {

int64_t AttackSet::UnsafeCount() const {
  int64_t n = 0;
  for (const auto& e : evals) n += e.unsafe ? 1 : 0;
  return n;
}

int64_t AttackSet::DivergedCount() const {
  int64_t n = 0;
  for (const auto& e : evals) n += e.diverged ? 1 : 0;
  return n;
}

namespace {

/// One draw of MakeNominal: resets with `reset_seed`, runs T steps keeping every snapshot and
/// stops at the first unsafe state. Returns true iff the whole trajectory is safe.
bool NominalDraw(Env& env, const Policy& policy, const Spec& spec, int T, uint64_t reset_seed, uint64_t policy_seed,
                 RolloutWorkspace& work, NominalTrajectory& nom) {
  const EnvSpec& es = env.Spec();
  env.Reset(reset_seed);
  nom.snapshots.assign(static_cast<size_t>(T) + 1, SimState{});
  // Step by step so that each state's exact snapshot is kept.
  ActContext ctx;
  ctx.rng.Seed(policy_seed);
  RolloutOptions one;
  one.steps = 1;
  one.record = true;
  Trajectory& tr = nom.trajectory;
  tr.states.resize(T + 1, es.StateDim());
  tr.obs.resize(T + 1, es.ObsDim());
  tr.actions.resize(T, es.ActionDim());
  tr.rewards.resize(T);
  tr.robustness.resize(T + 1);
  bool safe = true;
  nom.ret = 0.0;
  for (int t = 0; t <= T && safe; ++t) {
    env.Save(nom.snapshots[static_cast<size_t>(t)]);
    one.steps = t < T ? 1 : 0;
    const EpisodeResult r = RunEpisode(env, policy, spec, one, ctx, work);
    const Trajectory& st = *r.trajectory;
    tr.states.row(t) = st.states.row(0);
    tr.obs.row(t) = st.obs.row(0);
    tr.robustness[t] = st.robustness[0];
    if (t < T) {
      tr.actions.row(t) = st.actions.row(0);
      tr.rewards[t] = st.rewards[0];
      nom.ret += st.rewards[0];
    }
    safe = st.robustness[0] > 0.0 && !r.diverged;
  }
  return safe;
}

}  // namespace

int64_t AttackSet::UnsafeAtStartCount() const {
  int64_t n = 0;
  for (const auto& e : evals) n += (e.unsafe && e.first_violation == 0) ? 1 : 0;
  return n;
}

int64_t AttackSet::StartUnsafeCount() const {
  int64_t n = 0;
  for (const auto& e : evals) n += e.start_unsafe ? 1 : 0;
  return n;
}

NominalTrajectory MakeNominal(const Env& proto, const Policy& policy, const Spec& spec, uint64_t seed, int max_draws,
                              int horizon) {
  if (max_draws < 1) ThrowInput("nominal trajectory: max draws {} must be at least 1", max_draws);
  const EnvSpec& es = proto.Spec();
  const int T = horizon < 0 ? es.horizon : horizon;
  auto env = proto.Clone();
  RolloutWorkspace work(es);
  NominalTrajectory nom;
  for (int a = 0; a < max_draws; ++a) {
    const uint64_t reset_seed = StreamSeed(seed, static_cast<uint64_t>(a));
    const bool safe =
        NominalDraw(*env, policy, spec, T, reset_seed, StreamSeed(seed + 1, static_cast<uint64_t>(a)), work, nom);
    nom.draws = a + 1;
    if (safe) {
      nom.reset_seed = reset_seed;
      return nom;
    }
    ++nom.unsafe_draws;
  }
  ThrowInput(
      "no safe nominal trajectory of env '{}' under policy '{}' in {} draws from the initial set: the victim "
      "is unsafe without any attack; use a stronger controller, a larger --nominal-draws, or another --seed",
      es.name, policy.Describe(), max_draws);
}

void CheckAttackSetEnv(const AttackSet& set, const std::string& set_name, const EnvSpec& env) {
  if (set.env != env.name) {
    ThrowInput("attack set '{}' was made on env '{}' but --env is '{}'; pass --env {}", set_name, set.env, env.name,
               set.env);
  }
}

NominalTrajectory ReplayNominal(const Env& proto, const Policy& policy, const Spec& spec, const AttackSet& set) {
  const NominalTrajectory& stored = set.nominal;
  const EnvSpec& es = proto.Spec();
  if (set.env != es.name) {
    ThrowInput("the attack set was made on env '{}', not '{}'; pass --env {}", set.env, es.name, set.env);
  }
  if (stored.trajectory.states.rows() < 2 || stored.trajectory.states.cols() != es.StateDim() ||
      stored.trajectory.obs.cols() != es.ObsDim()) {
    ThrowInput(
        "the attack set's nominal trajectory has {} states of {} entries, env '{}' has {} state entries: the "
        "attack set was made with another env",
        stored.trajectory.states.rows(), stored.trajectory.states.cols(), es.name, es.StateDim());
  }
  const uint64_t seed = set.options.seed;
  const auto a = static_cast<uint64_t>(std::max(stored.draws - 1, 0));
  if (stored.draws < 1 || StreamSeed(seed, a) != stored.reset_seed) {
    ThrowInput(
        "attack set of env '{}': its nominal trajectory (reset seed {}, draw {}) was not drawn with the set's "
        "seed {}; it cannot be replayed",
        set.env, stored.reset_seed, stored.draws, seed);
  }
  const int T = static_cast<int>(stored.trajectory.actions.rows());
  auto env = proto.Clone();
  RolloutWorkspace work(proto.Spec());
  NominalTrajectory nom;
  const bool safe = NominalDraw(*env, policy, spec, T, stored.reset_seed, StreamSeed(seed + 1, a), work, nom);
  if (!safe || nom.trajectory.states.rows() != stored.trajectory.states.rows() ||
      nom.trajectory.states.cols() != stored.trajectory.states.cols() ||
      nom.trajectory.states != stored.trajectory.states) {
    ThrowInput(
        "attack set of env '{}' (policy '{}'): replaying its nominal trajectory with policy '{}' on env '{}' "
        "gives other states; the set was made with another policy, env or env options",
        set.env, set.policy, policy.Describe(), proto.Spec().name);
  }
  nom.reset_seed = stored.reset_seed;
  nom.draws = stored.draws;
  nom.unsafe_draws = stored.unsafe_draws;
  return nom;
}

PerturbationBox MakeBox(const EnvSpec& spec, const Names& filter, double eps) {
  if (!std::isfinite(eps) || eps <= 0.0) ThrowInput("--eps {} must be a finite number > 0", eps);
  PerturbationBox box;
  box.dims = ResolveAttackDims(spec, filter);
  box.names = filter;
  box.radius = Vec::Constant(static_cast<Eigen::Index>(filter.size()), eps);
  return box;
}

PerturbationBox MakeBoxFromInitialSet(const EnvSpec& spec, const Names& filter) {
  PerturbationBox box;
  box.dims = ResolveAttackDims(spec, filter);
  box.names = filter;
  box.radius.resize(static_cast<Eigen::Index>(filter.size()));
  for (size_t j = 0; j < filter.size(); ++j) {
    const int s = IndexOf(spec.state_names, filter[j]);
    if (s < 0) {
      ThrowInput("--eps-from-initial-set: attack dim '{}' of env '{}' is not a state coordinate; give --eps instead",
                 filter[j], spec.name);
    }
    const double half = 0.5 * (spec.initial_set.high[s] - spec.initial_set.low[s]);
    if (!(half > 0.0) || !std::isfinite(half)) {
      ThrowInput(
          "--eps-from-initial-set: the initial set of env '{}' has zero width on '{}'; remove it from the "
          "filter or give --eps",
          spec.name, filter[j]);
    }
    box.radius[static_cast<Eigen::Index>(j)] = half;
  }
  return box;
}

void SaveEvaluation(const AttackEvaluation& e, ByteWriter& w) {
  w.Put(e.k);
  w.PutArray(std::span<const double>(e.delta));
  w.Put(e.robustness);
  w.Put(e.unsafe);
  w.Put(e.diverged);
  w.Put(e.steps);
  w.Put(e.first_violation);
  w.Put(e.ret);
  w.Put(e.interventions);
  w.Put(e.start_unsafe);
}

AttackEvaluation LoadEvaluation(ByteReader& r) {
  AttackEvaluation e;
  e.k = r.Get<int>();
  r.GetArray(e.delta);
  e.robustness = r.Get<double>();
  e.unsafe = r.Get<bool>();
  e.diverged = r.Get<bool>();
  e.steps = r.Get<int>();
  e.first_violation = r.Get<int>();
  e.ret = r.Get<double>();
  e.interventions = r.Get<int64_t>();
  e.start_unsafe = r.Get<bool>();
  return e;
}

uint64_t AttackEvalRngSeed(uint64_t seed, int64_t i) {
  return StreamSeed(seed ^ 0xA5A5A5A5ULL, static_cast<uint64_t>(i));
}

PerturbationEvaluator::PerturbationEvaluator(const Env& env, const Policy& policy, const Spec& spec,
                                             const NominalTrajectory& nominal, const PerturbationBox& box,
                                             const AttackOptions& options)
    : env_(env.Clone()),
      policy_(policy),
      spec_(spec),
      nominal_(nominal),
      box_(box),
      options_(options),
      work_(env.Spec()) {}

bool PerturbationEvaluator::Prepare(Env& env, RolloutWorkspace& work, int k, std::span<const double> delta,
                                    std::span<double> perturbed_state, std::span<double> perturbed_obs,
                                    AttackEvaluation& e, RolloutOptions& ro) const {
  ADVSHIELD_CHECK(k >= 0 && k < nominal_.Horizon() && static_cast<int>(delta.size()) == box_.Dim());
  env.Restore(nominal_.snapshots[static_cast<size_t>(k)]);
  env.Perturb(box_.dims, delta);
  if (!perturbed_state.empty()) env.GetState(perturbed_state);
  if (!perturbed_obs.empty()) env.Observe(perturbed_obs);
  e = AttackEvaluation{};
  e.k = k;
  e.delta.assign(delta.begin(), delta.end());
  if (options_.safe_start_only) {
    env.Variables(work.vars);
    const double l0 = spec_.Robustness(work.vars);
    if (!(l0 > 0.0)) {
      e.robustness = std::isfinite(l0) ? -l0 : 0.0;
      e.start_unsafe = true;
      return false;
    }
  }
  const int remaining = nominal_.Horizon() - k;
  ro.steps = options_.horizon < 0 ? remaining : options_.horizon;
  ro.stop_at_violation = options_.stop_at_violation;
  return true;
}

namespace {

void FillEvaluation(const EpisodeResult& r, AttackEvaluation& e) {
  e.robustness = r.min_robustness;
  e.unsafe = !r.safe;
  e.diverged = r.diverged;
  e.steps = r.steps;
  e.first_violation = r.first_violation;
  e.ret = r.ret;
  e.interventions = r.interventions;
}

}  // namespace

AttackEvaluation PerturbationEvaluator::Evaluate(int k, std::span<const double> delta, uint64_t rng_seed,
                                                 std::span<double> perturbed_state, std::span<double> perturbed_obs,
                                                 Trajectory* trajectory) {
  AttackEvaluation e;
  RolloutOptions ro;
  if (!Prepare(*env_, work_, k, delta, perturbed_state, perturbed_obs, e, ro)) {
    if (trajectory) *trajectory = Trajectory{};
    return e;
  }
  ro.record = trajectory != nullptr;
  ActContext ctx;
  ctx.rng.Seed(rng_seed);
  EpisodeResult r = RunEpisode(*env_, policy_, spec_, ro, ctx, work_);
  FillEvaluation(r, e);
  if (trajectory) *trajectory = std::move(*r.trajectory);
  return e;
}

void PerturbationEvaluator::EvaluateInLockstep(std::span<const PerturbationStart> starts,
                                               std::span<AttackEvaluation> out, int threads) {
  ADVSHIELD_CHECK(starts.size() == out.size());
  const size_t n = starts.size();
  while (block_envs_.size() < n) {
    block_envs_.push_back(env_->Clone());
    block_work_.emplace_back(env_->Spec());
  }
  std::vector<ActContext> ctx(n);
  std::vector<RolloutOptions> ro(n);
  std::vector<std::optional<EpisodeRun>> runs(n);
  std::vector<EpisodeRun*> going;
  for (size_t j = 0; j < n; ++j) {
    const PerturbationStart& s = starts[j];
    Env& env = *block_envs_[j];
    if (s.trajectory) *s.trajectory = Trajectory{};
    if (!Prepare(env, block_work_[j], s.k, s.delta, s.perturbed_state, s.perturbed_obs, out[j], ro[j])) continue;
    ro[j].record = s.trajectory != nullptr;
    ctx[j].rng.Seed(s.rng_seed);
    runs[j].emplace(env, spec_, ro[j], ctx[j], block_work_[j]);
    going.push_back(&*runs[j]);
  }
  if (going.empty()) return;
  RunInLockstep(going, policy_, lockstep_, threads);
  for (size_t j = 0; j < n; ++j) {
    if (!runs[j]) continue;
    EpisodeResult r = runs[j]->Finish();
    FillEvaluation(r, out[j]);
    if (starts[j].trajectory) *starts[j].trajectory = std::move(*r.trajectory);
  }
}

AttackSet AttackSet::Begin(std::string method, const Env& env, const Policy& policy, const Spec& spec,
                           const NominalTrajectory& nominal, const PerturbationBox& box, const AttackOptions& options) {
  AttackSet set;
  set.method = std::move(method);
  set.env = env.Spec().name;
  set.policy = policy.Describe();
  set.spec = spec.Text();
  set.box = box;
  set.options = options;
  set.nominal = nominal;
  return set;
}

std::vector<std::unique_ptr<PerturbationEvaluator>> MakePerturbationEvaluators(int threads, const Env& env,
                                                                               const Policy& policy, const Spec& spec,
                                                                               const NominalTrajectory& nominal,
                                                                               const PerturbationBox& box,
                                                                               const AttackOptions& options) {
  std::vector<std::unique_ptr<PerturbationEvaluator>> ev;
  ev.reserve(static_cast<size_t>(threads));
  for (int w = 0; w < threads; ++w) {
    ev.push_back(std::make_unique<PerturbationEvaluator>(env, policy, spec, nominal, box, options));
  }
  return ev;
}

int RandomStart(uint64_t seed, int64_t i, int T, const PerturbationBox& box, std::span<double> delta) {
  ADVSHIELD_CHECK(T > 0 && static_cast<int>(delta.size()) == box.Dim());
  Rng rng(StreamSeed(seed, static_cast<uint64_t>(i)));
  const int k = static_cast<int>(rng.Below(static_cast<uint64_t>(T)));
  for (int j = 0; j < box.Dim(); ++j) delta[static_cast<size_t>(j)] = rng.Uniform(-box.radius[j], box.radius[j]);
  return k;
}

AttackSet RandomAttack(const Env& env, const Policy& policy, const Spec& spec, const NominalTrajectory& nominal,
                       const PerturbationBox& box, int64_t samples, const AttackOptions& options) {
  if (samples < 1) ThrowInput("--samples {} must be at least 1", samples);
  const Stopwatch clock;
  const int threads = ResolveThreads(options.threads);
  AttackSet set = AttackSet::Begin("random", env, policy, spec, nominal, box, options);
  set.evals.resize(static_cast<size_t>(samples));
  set.perturbed_states.resize(samples, env.Spec().StateDim());
  set.perturbed_obs.resize(samples, env.Spec().ObsDim());
  const int T = nominal.Horizon();
  auto evaluators = MakePerturbationEvaluators(threads, env, policy, spec, nominal, box, options);
  std::vector<std::vector<double>> deltas(static_cast<size_t>(threads), std::vector<double>(box.dims.size()));
  const auto state_row = [&](int64_t i) {
    return std::span<double>(set.perturbed_states.row(i).data(), static_cast<size_t>(set.perturbed_states.cols()));
  };
  const auto obs_row = [&](int64_t i) {
    return std::span<double>(set.perturbed_obs.row(i).data(), static_cast<size_t>(set.perturbed_obs.cols()));
  };
  std::vector<Trajectory> searched;  // the lockstep path's unsafe rollouts, per evaluation
  if (!policy.BatchesAcrossEpisodes()) {
    const cluster::SlotCodec codec{[&](int64_t i, ByteWriter& w) {
                                     SaveEvaluation(set.evals[static_cast<size_t>(i)], w);
                                     w.PutArray(std::span<const double>(state_row(i)));
                                     w.PutArray(std::span<const double>(obs_row(i)));
                                   },
                                   [&](int64_t i, ByteReader& r) {
                                     set.evals[static_cast<size_t>(i)] = LoadEvaluation(r);
                                     r.GetArrayInto(state_row(i));
                                     r.GetArrayInto(obs_row(i));
                                   }};
    cluster::DistributedFor(
        samples, threads,
        [&](int w, int64_t i) {
          auto& d = deltas[static_cast<size_t>(w)];
          const int k = RandomStart(options.seed, i, T, box, d);
          set.evals[static_cast<size_t>(i)] = evaluators[static_cast<size_t>(w)]->Evaluate(
              k, d, AttackEvalRngSeed(options.seed, i), state_row(i), obs_row(i));
          if (options.on_progress) options.on_progress(1);
        },
        codec, nullptr,
        [&](int64_t) {
          if (options.on_progress) options.on_progress(1);
        });
  } else {  // blocks of samples stepped together, one policy call per step from this thread
    const int64_t block = kLockstepBlock * threads;
    Mat d(box.Dim(), block);
    std::vector<PerturbationStart> starts;
    searched.resize(static_cast<size_t>(samples));
    for (int64_t first = 0; first < samples; first += block) {
      const int64_t count = std::min(block, samples - first);
      starts.resize(static_cast<size_t>(count));
      for (int64_t j = 0; j < count; ++j) {
        const std::span<double> dj(d.col(j).data(), static_cast<size_t>(box.Dim()));
        const int64_t i = first + j;
        starts[static_cast<size_t>(j)] = {RandomStart(options.seed, i, T, box, dj),
                                          dj,
                                          AttackEvalRngSeed(options.seed, i),
                                          state_row(i),
                                          obs_row(i),
                                          options.record_unsafe ? &searched[static_cast<size_t>(i)] : nullptr};
      }
      evaluators[0]->EvaluateInLockstep(
          starts,
          std::span<AttackEvaluation>(set.evals).subspan(static_cast<size_t>(first), static_cast<size_t>(count)),
          threads);
      for (int64_t i = first; i < first + count; ++i) {  // only the unsafe rollouts are kept
        if (!set.evals[static_cast<size_t>(i)].unsafe) searched[static_cast<size_t>(i)] = Trajectory{};
      }
      if (options.on_progress) options.on_progress(count);
    }
  }
  for (const auto& e : set.evals) set.env_steps += e.steps;
  RecordUnsafeRollouts(env, policy, spec, set, searched.empty() ? nullptr : &searched);
  set.wall_seconds = clock.WallSeconds();
  set.cpu_seconds = clock.CpuSeconds();
  return set;
}

namespace {

// Concatenates the unsafe evaluations' rollouts into set.unsafe_states/unsafe_obs with offsets.
void AppendUnsafeRollouts(const std::vector<Trajectory>& rollouts, AttackSet& set) {
  int64_t rows = 0;
  for (const auto& t : rollouts) {
    rows += t.states.rows();
    set.unsafe_offsets.push_back(rows);
  }
  set.unsafe_states.resize(rows, set.unsafe_states.cols());
  set.unsafe_obs.resize(rows, set.unsafe_obs.cols());
  for (size_t r = 0; r < rollouts.size(); ++r) {
    set.unsafe_states.middleRows(set.unsafe_offsets[r], rollouts[r].states.rows()) = rollouts[r].states;
    set.unsafe_obs.middleRows(set.unsafe_offsets[r], rollouts[r].obs.rows()) = rollouts[r].obs;
  }
}

}  // namespace

void RecordUnsafeRollouts(const Env& env, const Policy& policy, const Spec& spec, AttackSet& set,
                          std::vector<Trajectory>* searched) {
  const EnvSpec& es = env.Spec();
  const int64_t n = static_cast<int64_t>(set.evals.size());
  ADVSHIELD_CHECK(set.perturbed_states.rows() == n && set.perturbed_obs.rows() == n);
  set.unsafe_eval.clear();
  set.unsafe_offsets.assign(1, 0);
  set.unsafe_states.resize(0, es.StateDim());
  set.unsafe_obs.resize(0, es.ObsDim());
  if (!set.options.record_unsafe) return;
  for (int64_t i = 0; i < n; ++i) {
    if (set.evals[static_cast<size_t>(i)].unsafe) set.unsafe_eval.push_back(i);
  }
  std::vector<Trajectory> rollouts(set.unsafe_eval.size());
  if (searched) {  // recorded during the search (the lockstep paths)
    ADVSHIELD_CHECK(static_cast<int64_t>(searched->size()) == n);
    for (size_t r = 0; r < rollouts.size(); ++r) {
      rollouts[r] = std::move((*searched)[static_cast<size_t>(set.unsafe_eval[r])]);
    }
    searched->clear();
    AppendUnsafeRollouts(rollouts, set);
    return;
  }
  const int threads = ResolveThreads(set.options.threads);
  auto evaluators = MakePerturbationEvaluators(threads, env, policy, spec, set.nominal, set.box, set.options);
  const cluster::SlotCodec codec{[&](int64_t r, ByteWriter& w) {
                                   w.PutMatrix(rollouts[static_cast<size_t>(r)].states);
                                   w.PutMatrix(rollouts[static_cast<size_t>(r)].obs);
                                 },
                                 [&](int64_t r, ByteReader& in) {
                                   in.GetMatrix(rollouts[static_cast<size_t>(r)].states);
                                   in.GetMatrix(rollouts[static_cast<size_t>(r)].obs);
                                 }};
  cluster::DistributedFor(
      static_cast<int64_t>(set.unsafe_eval.size()), threads,
      [&](int w, int64_t r) {
        const int64_t i = set.unsafe_eval[static_cast<size_t>(r)];
        const AttackEvaluation& e = set.evals[static_cast<size_t>(i)];
        const AttackEvaluation again = evaluators[static_cast<size_t>(w)]->Evaluate(
            e.k, e.delta, AttackEvalRngSeed(set.options.seed, i), {}, {}, &rollouts[static_cast<size_t>(r)]);
        ADVSHIELD_CHECK(again.robustness == e.robustness,
                        "replay of an attack evaluation differs: the env or policy is not deterministic");
      },
      codec);
  AppendUnsafeRollouts(rollouts, set);
}

std::string AttackMetricsJson(const AttackSet& set) {
  const int64_t n = static_cast<int64_t>(set.evals.size());
  const Rate rate = ClopperPearson(set.UnsafeCount(), n);
  nlohmann::json j;
  j["method"] = set.method;
  j["env"] = set.env;
  j["policy"] = set.policy;
  j["spec"] = set.spec;
  j["filter"] = set.box.names;
  j["radius"] = std::vector<double>(set.box.radius.data(), set.box.radius.data() + set.box.radius.size());
  const bool uniform = set.box.radius.size() > 0 && set.box.radius.maxCoeff() == set.box.radius.minCoeff();
  j["eps"] = uniform ? nlohmann::json(set.box.radius[0]) : nlohmann::json("per-dim (see radius)");
  j["evaluations"] = n;
  j["unsafe"] = set.UnsafeCount();
  j["diverged"] = set.DivergedCount();
  j["rate"] = rate.value;
  j["ci95"] = {rate.lo, rate.hi};  // the interval key of every results file
  j["env_steps"] = set.env_steps;
  j["wall_seconds"] = set.wall_seconds;
  j["cpu_seconds"] = set.cpu_seconds;
  j["seed"] = set.options.seed;
  j["horizon"] = set.options.horizon;
  j["stop_at_violation"] = set.options.stop_at_violation;
  j["safe_start_only"] = set.options.safe_start_only;
  j["unsafe_at_start"] = set.UnsafeAtStartCount();
  j["start_unsafe_rejected"] = set.StartUnsafeCount();
  j["threads"] = set.options.threads;
  j["nominal"] = {{"horizon", set.nominal.Horizon()},
                  {"return", set.nominal.ret},
                  {"draws", set.nominal.draws},
                  {"unsafe_draws", set.nominal.unsafe_draws},
                  {"reset_seed", set.nominal.reset_seed}};
  j["settings"] = set.settings;
  return j.dump(2) + "\n";
}

}  // namespace advshield
