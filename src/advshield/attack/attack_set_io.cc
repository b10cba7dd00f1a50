// HDF5 storage of an AttackSet (schema in docs/attackset.md).
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>

#include "advshield/attack/attack.h"
#include "advshield/core/error.h"
#include "advshield/io/hdf5.h"

namespace advshield {

namespace {

constexpr const char* kFormat = "advshield.attackset";
constexpr int64_t kVersion = 1;

std::vector<double> Flat(const RowMat& m) { return std::vector<double>(m.data(), m.data() + m.size()); }

void WriteMatrix(const h5::Node& g, const std::string& name, const RowMat& m) {
  g.Write(name, Flat(m), {static_cast<uint64_t>(m.rows()), static_cast<uint64_t>(m.cols())});
}

RowMat ReadMatrix(const h5::Node& g, const std::string& name) {
  std::vector<uint64_t> dims;
  const auto v = g.ReadDoubles(name, &dims);
  if (dims.size() != 2) ThrowInput("dataset '{}' in '{}' should be 2-D", name, g.File());
  RowMat m(static_cast<Eigen::Index>(dims[0]), static_cast<Eigen::Index>(dims[1]));
  std::copy(v.begin(), v.end(), m.data());
  return m;
}

Vec ReadVector(const h5::Node& g, const std::string& name) {
  const auto v = g.ReadDoubles(name);
  return Eigen::Map<const Vec>(v.data(), static_cast<Eigen::Index>(v.size()));
}

/// True for a whole number in [0, 2^53] (a count or row index stored as a double).
bool IsCount(double v) { return v >= 0.0 && v <= 9007199254740992.0 && v == std::floor(v); }

/// InputError unless every index of a loaded set points inside it: each evaluation's k into
/// the nominal trajectory, the perturbed-state rows one per evaluation, each unsafe rollout
/// into the evaluations and its row range into the rollout matrices.
void CheckIndices(const AttackSet& s, const std::string& path) {
  const int64_t n = static_cast<int64_t>(s.evals.size());
  const int64_t states = s.nominal.trajectory.states.rows();
  for (int64_t i = 0; i < n; ++i) {
    const auto& e = s.evals[static_cast<size_t>(i)];
    if (e.k < 0 || e.k >= std::max<int64_t>(states, 1) || e.steps < 0) {
      ThrowInput("'{}': evaluation {} has k {} and {} steps, outside the {}-state nominal trajectory", path, i, e.k,
                 e.steps, states);
    }
  }
  for (const RowMat* m : {&s.perturbed_states, &s.perturbed_obs}) {
    if (m->rows() != 0 && m->rows() != n) {
      ThrowInput("'{}': {} perturbed-state rows for {} evaluations", path, m->rows(), n);
    }
  }
  const auto& off = s.unsafe_offsets;
  if (off.size() != s.unsafe_eval.size() + 1 || off.front() != 0 || off.back() != s.unsafe_states.rows() ||
      s.unsafe_obs.rows() != s.unsafe_states.rows()) {
    ThrowInput("'{}': unsafe_rollouts/offsets does not match its eval_index, states and obs", path);
  }
  for (size_t r = 0; r < s.unsafe_eval.size(); ++r) {
    if (s.unsafe_eval[r] < 0 || s.unsafe_eval[r] >= n || off[r + 1] < off[r]) {
      ThrowInput("'{}': unsafe rollout {} points at evaluation {} (of {}) or has a negative length", path, r,
                 s.unsafe_eval[r], n);
    }
  }
}

}  // namespace

void SaveAttackSet(const AttackSet& set, const std::string& path) {
  h5::WriteFileAtomic(path, [&](const h5::Node& f) {
    f.SetAttr("format", std::string(kFormat));
    f.SetAttr("version", kVersion);
    f.SetAttr("method", set.method);
    f.SetAttr("env", set.env);
    f.SetAttr("policy", set.policy);
    f.SetAttr("spec", set.spec);
    f.SetAttr("filter", nlohmann::json(set.box.names).dump());
    f.SetAttr("seed", static_cast<int64_t>(set.options.seed));
    f.SetAttr("horizon_option", static_cast<int64_t>(set.options.horizon));
    f.SetAttr("stop_at_violation", static_cast<int64_t>(set.options.stop_at_violation));
    f.SetAttr("safe_start_only", static_cast<int64_t>(set.options.safe_start_only));
    f.SetAttr("env_steps", set.env_steps);
    f.SetAttr("wall_seconds", set.wall_seconds);
    f.SetAttr("cpu_seconds", set.cpu_seconds);
    f.SetAttr("settings", set.settings.dump());
    const uint64_t d = static_cast<uint64_t>(set.box.Dim());
    f.Write("box_dims", std::vector<int32_t>(set.box.dims.begin(), set.box.dims.end()), {d});
    f.Write("box_radius", std::vector<double>(set.box.radius.data(), set.box.radius.data() + d), {d});

    const h5::Node nom = f.CreateGroup("nominal");
    nom.SetAttr("return", set.nominal.ret);
    nom.SetAttr("reset_seed", static_cast<int64_t>(set.nominal.reset_seed));
    nom.SetAttr("draws", static_cast<int64_t>(set.nominal.draws));
    nom.SetAttr("unsafe_draws", static_cast<int64_t>(set.nominal.unsafe_draws));
    const Trajectory& t = set.nominal.trajectory;
    WriteMatrix(nom, "states", t.states);
    WriteMatrix(nom, "obs", t.obs);
    WriteMatrix(nom, "actions", t.actions);
    nom.Write("rewards", std::vector<double>(t.rewards.data(), t.rewards.data() + t.rewards.size()),
              {static_cast<uint64_t>(t.rewards.size())});
    nom.Write("robustness", std::vector<double>(t.robustness.data(), t.robustness.data() + t.robustness.size()),
              {static_cast<uint64_t>(t.robustness.size())});

    const h5::Node ev = f.CreateGroup("evals");
    const uint64_t n = set.evals.size();
    std::vector<int32_t> k(n), steps(n), first(n);
    std::vector<double> delta(n * d), rob(n), ret(n), interventions(n);
    std::vector<uint8_t> unsafe(n), diverged(n), start_unsafe(n);
    for (size_t i = 0; i < n; ++i) {
      const auto& e = set.evals[i];
      k[i] = e.k;
      steps[i] = e.steps;
      first[i] = e.first_violation;
      rob[i] = e.robustness;
      ret[i] = e.ret;
      interventions[i] = static_cast<double>(e.interventions);
      unsafe[i] = e.unsafe;
      diverged[i] = e.diverged;
      start_unsafe[i] = e.start_unsafe;
      std::copy(e.delta.begin(), e.delta.end(), delta.begin() + static_cast<std::ptrdiff_t>(i * d));
    }
    ev.Write("k", k, {n});
    ev.Write("delta", delta, {n, d});
    ev.Write("robustness", rob, {n});
    ev.Write("unsafe", unsafe, {n});
    ev.Write("diverged", diverged, {n});
    ev.Write("start_unsafe", start_unsafe, {n});
    ev.Write("steps", steps, {n});
    ev.Write("first_violation", first, {n});
    ev.Write("return", ret, {n});
    ev.Write("interventions", interventions, {n});
    WriteMatrix(ev, "perturbed_state", set.perturbed_states);
    WriteMatrix(ev, "perturbed_obs", set.perturbed_obs);

    const h5::Node un = f.CreateGroup("unsafe_rollouts");
    std::vector<int32_t> idx(set.unsafe_eval.begin(), set.unsafe_eval.end());
    un.Write("eval_index", idx, {idx.size()});
    std::vector<double> offs(set.unsafe_offsets.begin(), set.unsafe_offsets.end());
    un.Write("offsets", offs, {offs.size()});
    WriteMatrix(un, "states", set.unsafe_states);
    WriteMatrix(un, "obs", set.unsafe_obs);
  });
}

AttackSet LoadAttackSet(const std::string& path) {
  const h5::Node f = h5::OpenFile(path);
  if (!f.HasAttr("format") || f.GetString("format") != kFormat) {
    ThrowInput("'{}' is not an advshield attack set (attribute format != {})", path, kFormat);
  }
  const int64_t version = f.GetInt("version");
  if (version != kVersion)
    ThrowInput("'{}' has attack-set version {}; this build reads version {}", path, version, kVersion);
  AttackSet s;
  s.method = f.GetString("method");
  s.env = f.GetString("env");
  s.policy = f.GetString("policy");
  s.spec = f.GetString("spec");
  try {
    s.box.names = nlohmann::json::parse(f.GetString("filter")).get<Names>();
  } catch (const nlohmann::json::exception&) {
    ThrowInput("'{}': attribute 'filter' is not a JSON list of dim names", path);
  }
  s.options.seed = static_cast<uint64_t>(f.GetInt("seed"));
  s.options.horizon = static_cast<int>(f.GetInt("horizon_option"));
  s.options.stop_at_violation = f.GetInt("stop_at_violation") != 0;
  s.options.safe_start_only = f.HasAttr("safe_start_only") && f.GetInt("safe_start_only") != 0;
  s.env_steps = f.GetInt("env_steps");
  s.wall_seconds = f.GetDouble("wall_seconds");
  s.cpu_seconds = f.GetDouble("cpu_seconds");
  try {
    s.settings = nlohmann::json::parse(f.GetString("settings"));
  } catch (const nlohmann::json::exception&) {
    ThrowInput("'{}': attribute settings is not valid JSON (a damaged attack set; rerun the attack)", path);
  }
  const auto dims = f.ReadInts("box_dims");
  s.box.dims.assign(dims.begin(), dims.end());
  s.box.radius = ReadVector(f, "box_radius");
  if (s.box.radius.size() != static_cast<Eigen::Index>(s.box.dims.size()) || s.box.names.size() != s.box.dims.size()) {
    ThrowInput("'{}' is inconsistent: box dims, radius and filter names differ in length", path);
  }
  const h5::Node nom = f.OpenGroup("nominal");
  s.nominal.ret = nom.GetDouble("return");
  s.nominal.reset_seed = static_cast<uint64_t>(nom.GetInt("reset_seed"));
  s.nominal.draws = static_cast<int>(nom.GetInt("draws"));
  s.nominal.unsafe_draws = static_cast<int>(nom.GetInt("unsafe_draws"));
  s.nominal.trajectory.states = ReadMatrix(nom, "states");
  s.nominal.trajectory.obs = ReadMatrix(nom, "obs");
  s.nominal.trajectory.actions = ReadMatrix(nom, "actions");
  s.nominal.trajectory.rewards = ReadVector(nom, "rewards");
  s.nominal.trajectory.robustness = ReadVector(nom, "robustness");

  const h5::Node ev = f.OpenGroup("evals");
  const auto k = ev.ReadInts("k");
  std::vector<uint64_t> ddims;
  const auto delta = ev.ReadDoubles("delta", &ddims);
  const auto rob = ev.ReadDoubles("robustness");
  const auto unsafe = ev.ReadBytes("unsafe");
  const auto diverged = ev.ReadBytes("diverged");
  const auto steps = ev.ReadInts("steps");
  const auto first = ev.ReadInts("first_violation");
  const auto ret = ev.ReadDoubles("return");
  const size_t n = k.size();
  // Optional (absent in files without shield data): interventions per evaluation.
  const auto start_unsafe = ev.Has("start_unsafe") ? ev.ReadBytes("start_unsafe") : std::vector<uint8_t>(n, 0);
  const auto interventions = ev.Has("interventions") ? ev.ReadDoubles("interventions") : std::vector<double>(n, 0.0);
  const size_t d = s.box.dims.size();
  if (delta.size() != n * d || rob.size() != n || unsafe.size() != n || diverged.size() != n || steps.size() != n ||
      first.size() != n || ret.size() != n || interventions.size() != n || start_unsafe.size() != n) {
    ThrowInput("'{}' is inconsistent: the evals datasets differ in length", path);
  }
  s.evals.resize(n);
  for (size_t i = 0; i < n; ++i) {
    auto& e = s.evals[i];
    e.k = k[i];
    e.delta.assign(delta.begin() + static_cast<std::ptrdiff_t>(i * d),
                   delta.begin() + static_cast<std::ptrdiff_t>((i + 1) * d));
    e.robustness = rob[i];
    e.unsafe = unsafe[i] != 0;
    e.diverged = diverged[i] != 0;
    e.start_unsafe = start_unsafe[i] != 0;
    e.steps = steps[i];
    e.first_violation = first[i];
    e.ret = ret[i];
    if (!IsCount(interventions[i])) ThrowInput("'{}': evaluation {} has {} interventions", path, i, interventions[i]);
    e.interventions = static_cast<int64_t>(interventions[i]);
  }
  s.perturbed_states = ReadMatrix(ev, "perturbed_state");
  s.perturbed_obs = ReadMatrix(ev, "perturbed_obs");
  const h5::Node un = f.OpenGroup("unsafe_rollouts");
  const auto idx = un.ReadInts("eval_index");
  s.unsafe_eval.assign(idx.begin(), idx.end());
  const auto offs = un.ReadDoubles("offsets");
  for (const double o : offs) {
    if (!IsCount(o)) ThrowInput("'{}': unsafe_rollouts/offsets holds {}, not a row count", path, o);
  }
  s.unsafe_offsets.assign(offs.begin(), offs.end());
  s.unsafe_states = ReadMatrix(un, "states");
  s.unsafe_obs = ReadMatrix(un, "obs");
  CheckIndices(s, path);
  return s;
}

}  // namespace advshield
