// The detector dataset (docs/pipeline.md "Detector dataset"; docs/detector.md "Labelling"):
// building it from an attack set, merging, stratified splitting and its HDF5 file.
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <memory>

#include "advshield/core/error.h"
#include "advshield/core/parallel.h"
#include "advshield/core/rng.h"
#include "advshield/io/hdf5.h"
#include "advshield/shield/detector.h"

namespace advshield {
namespace {

constexpr const char* kDatasetFormat = "advshield.detector-dataset";
constexpr int64_t kDatasetVersion = 1;

// Streams of BuildDetectorDataset's subsampling (second argument of StreamSeed).
enum : uint64_t { kSafeStream = 0, kUnsafeStream = 1 };

// Sorted uniform sample of m distinct indices out of [0, n) (Knuth's selection sampling,
// algorithm S): each m-subset is equally likely. m >= n selects everything.
std::vector<int64_t> SampleSorted(int64_t n, int64_t m, uint64_t seed) {
  std::vector<int64_t> out;
  if (m >= n) {
    out.resize(static_cast<size_t>(n));
    for (int64_t i = 0; i < n; ++i) out[static_cast<size_t>(i)] = i;
    return out;
  }
  out.reserve(static_cast<size_t>(m));
  Rng rng(seed);
  for (int64_t i = 0; i < n && static_cast<int64_t>(out.size()) < m; ++i) {
    const double left = static_cast<double>(n - i);
    const double need = static_cast<double>(m - static_cast<int64_t>(out.size()));
    if (left * rng.Uniform() < need) out.push_back(i);
  }
  return out;
}

bool RowFinite(const RowMat& m, int64_t r) { return m.row(r).allFinite(); }

DetectorDataset Select(const DetectorDataset& data, const std::vector<int64_t>& rows) {
  DetectorDataset out;
  out.env = data.env;
  out.obs_names = data.obs_names;
  out.obs.resize(static_cast<Eigen::Index>(rows.size()), data.obs.cols());
  out.labels.resize(rows.size());
  for (size_t i = 0; i < rows.size(); ++i) {
    out.obs.row(static_cast<Eigen::Index>(i)) = data.obs.row(rows[i]);
    out.labels[i] = data.labels[static_cast<size_t>(rows[i])];
  }
  return out;
}

}  // namespace

int64_t DetectorDataset::UnsafeCount() const {
  int64_t n = 0;
  for (int l : labels) n += l == kUnsafeLabel ? 1 : 0;
  return n;
}

DetectorDataset BuildDetectorDataset(const Env& env, const Policy& victim, const Spec& spec,
                                     const NominalTrajectory& nominal, const AttackSet& set,
                                     const DetectorDataOptions& options) {
  const EnvSpec& es = env.Spec();
  if (options.max_safe < 1) ThrowInput("--max-safe {} must be at least 1", options.max_safe);
  if (options.max_unsafe < 1) ThrowInput("--max-unsafe {} must be at least 1", options.max_unsafe);
  if (set.env != es.name) {
    ThrowInput("the attack set was made on env '{}' but the detector data are built for env '{}'; pass --env {}",
               set.env, es.name, set.env);
  }
  const int d = es.ObsDim();
  if (set.unsafe_obs.cols() != d || set.perturbed_obs.cols() != d) {
    ThrowInput("the attack set has {} observation entries but env '{}' has {}", set.unsafe_obs.cols(), es.name, d);
  }
  const int64_t nominal_rows = set.nominal.trajectory.obs.rows();
  if (static_cast<int64_t>(nominal.snapshots.size()) != nominal_rows) {
    ThrowInput(
        "the nominal trajectory has {} snapshots but the attack set's nominal trajectory has {} states; "
        "rebuild it with ReplayNominal",
        nominal.snapshots.size(), nominal_rows);
  }
  const int64_t n_eval = static_cast<int64_t>(set.evals.size());
  if (static_cast<int64_t>(set.unsafe_eval.size()) != set.UnsafeCount() ||
      static_cast<int64_t>(set.unsafe_offsets.size()) != set.UnsafeCount() + 1 ||
      set.unsafe_offsets.back() != set.unsafe_obs.rows()) {
    ThrowInput(
        "the attack set has {} unsafe evaluations but {} recorded unsafe rollouts; rerun the attack with its "
        "unsafe rollouts recorded (record_unsafe)",
        set.UnsafeCount(), set.unsafe_eval.size());
  }

  // Safe pool: the nominal trajectory (optionally), then every state of every safe
  // evaluation's rollout (steps + 1 rows each), in evaluation order.
  std::vector<int64_t> safe_eval;
  std::vector<int64_t> offsets{options.include_nominal ? nominal_rows : 0};
  for (int64_t i = 0; i < n_eval; ++i) {
    const AttackEvaluation& e = set.evals[static_cast<size_t>(i)];
    if (e.unsafe || e.start_unsafe) continue;  // a rejected start state violates phi: not safe data
    safe_eval.push_back(i);
    offsets.push_back(offsets.back() + e.steps + 1);
  }
  const int64_t pool = offsets.back();
  const std::vector<int64_t> pick = SampleSorted(pool, options.max_safe, StreamSeed(options.seed, kSafeStream));

  // Unsafe pool: the recorded rows of the unsafe rollouts (non-finite rows of diverged
  // rollouts are left out: no classifier can use them).
  std::vector<int64_t> unsafe_rows;
  unsafe_rows.reserve(static_cast<size_t>(set.unsafe_obs.rows()));
  for (int64_t r = 0; r < set.unsafe_obs.rows(); ++r) {
    if (RowFinite(set.unsafe_obs, r)) unsafe_rows.push_back(r);
  }
  const std::vector<int64_t> upick = SampleSorted(static_cast<int64_t>(unsafe_rows.size()), options.max_unsafe,
                                                  StreamSeed(options.seed, kUnsafeStream));

  DetectorDataset out;
  out.env = es.name;
  out.obs_names = es.obs_names;
  const int64_t n_safe = static_cast<int64_t>(pick.size()), n_unsafe = static_cast<int64_t>(upick.size());
  out.obs.resize(n_safe + n_unsafe, d);
  out.labels.assign(static_cast<size_t>(n_safe), kSafeLabel);
  out.labels.resize(static_cast<size_t>(n_safe + n_unsafe), kUnsafeLabel);

  // Nominal rows come first in the pool; then each safe evaluation owns the picks that fall
  // into its row range [offsets[j], offsets[j + 1]).
  auto first_pick = [&](int64_t row) {
    return static_cast<int64_t>(std::lower_bound(pick.begin(), pick.end(), row) - pick.begin());
  };
  const int64_t nominal_picks = first_pick(offsets[0]);
  for (int64_t p = 0; p < nominal_picks; ++p)
    out.obs.row(p) = set.nominal.trajectory.obs.row(pick[static_cast<size_t>(p)]);
  struct Task {
    int64_t eval, row0, pick_begin, pick_end;
  };
  std::vector<Task> tasks;
  for (size_t j = 0; j < safe_eval.size(); ++j) {
    const int64_t b = first_pick(offsets[j]), e = first_pick(offsets[j + 1]);
    if (e > b) tasks.push_back({safe_eval[j], offsets[j], b, e});
  }
  const int threads = ResolveThreads(options.threads);
  auto evaluators = MakePerturbationEvaluators(threads, env, victim, spec, nominal, set.box, set.options);
  std::vector<Trajectory> scratch(static_cast<size_t>(threads));
  // A replay that disagrees with the stored evaluation means the set was made with another
  // victim, spec or env; the first such evaluation (lowest index) is reported.
  std::vector<int64_t> mismatch(tasks.size(), -1);
  ParallelFor(static_cast<int64_t>(tasks.size()), threads, [&](int w, int64_t t) {
    const Task& task = tasks[static_cast<size_t>(t)];
    const AttackEvaluation& e = set.evals[static_cast<size_t>(task.eval)];
    Trajectory& tr = scratch[static_cast<size_t>(w)];
    const AttackEvaluation again = evaluators[static_cast<size_t>(w)]->Evaluate(
        e.k, e.delta, AttackEvalRngSeed(set.options.seed, task.eval), {}, {}, &tr);
    if (again.robustness != e.robustness || again.unsafe || tr.obs.rows() != e.steps + 1) {
      mismatch[static_cast<size_t>(t)] = task.eval;
      return;
    }
    for (int64_t p = task.pick_begin; p < task.pick_end; ++p) {
      out.obs.row(p) = tr.obs.row(pick[static_cast<size_t>(p)] - task.row0);
    }
  });
  for (size_t t = 0; t < tasks.size(); ++t) {
    if (mismatch[t] < 0) continue;
    const AttackEvaluation& e = set.evals[static_cast<size_t>(mismatch[t])];
    ThrowInput(
        "replaying safe evaluation {} of the attack set (k = {}) does not reproduce its stored robustness {}: "
        "the attack set was made with another policy, spec or env options than '{}' on '{}'",
        mismatch[t], e.k, e.robustness, victim.Describe(), es.name);
  }
  for (int64_t u = 0; u < n_unsafe; ++u) {
    out.obs.row(n_safe + u) = set.unsafe_obs.row(unsafe_rows[static_cast<size_t>(upick[static_cast<size_t>(u)])]);
  }
  return out;
}

DetectorDataset MergeDatasets(const std::vector<DetectorDataset>& parts) {
  if (parts.empty()) ThrowInput("no detector datasets to merge; give at least one");
  DetectorDataset out;
  out.env = parts[0].env;
  out.obs_names = parts[0].obs_names;
  int64_t rows = 0;
  for (size_t p = 0; p < parts.size(); ++p) {
    const DetectorDataset& d = parts[p];
    if (d.env != out.env) {
      ThrowInput("detector dataset {} is for env '{}' but dataset 0 is for env '{}'; merge data of one env only", p,
                 d.env, out.env);
    }
    if (d.obs.cols() != static_cast<Eigen::Index>(out.obs_names.size()) || d.obs_names != out.obs_names) {
      ThrowInput("detector dataset {} has {} observation entries but dataset 0 has {} (or other names)", p,
                 d.obs.cols(), out.obs_names.size());
    }
    rows += d.Size();
  }
  out.obs.resize(rows, static_cast<Eigen::Index>(out.obs_names.size()));
  int64_t r = 0;
  for (const DetectorDataset& d : parts) {
    if (d.Size() > 0) out.obs.middleRows(r, d.Size()) = d.obs;
    out.labels.insert(out.labels.end(), d.labels.begin(), d.labels.end());
    r += d.Size();
  }
  return out;
}

std::pair<DetectorDataset, DetectorDataset> SplitDataset(const DetectorDataset& data, double fraction, uint64_t seed) {
  if (!(fraction >= 0.0 && fraction < 1.0)) {
    ThrowInput("split fraction {} must be in [0, 1) (e.g. --test-fraction 0.2)", fraction);
  }
  std::vector<uint8_t> second(static_cast<size_t>(data.Size()), 0);
  for (int label : {kSafeLabel, kUnsafeLabel}) {
    std::vector<int64_t> rows;
    for (int64_t i = 0; i < data.Size(); ++i) {
      if (data.labels[static_cast<size_t>(i)] == label) rows.push_back(i);
    }
    // Partial Fisher-Yates: the first `take` entries become a uniform random subset.
    const int64_t n = static_cast<int64_t>(rows.size());
    const int64_t take = std::llround(fraction * static_cast<double>(n));
    Rng rng(StreamSeed(seed, static_cast<uint64_t>(label)));
    for (int64_t i = 0; i < take; ++i) {
      const int64_t j = i + static_cast<int64_t>(rng.Below(static_cast<uint64_t>(n - i)));
      std::swap(rows[static_cast<size_t>(i)], rows[static_cast<size_t>(j)]);
      second[static_cast<size_t>(rows[static_cast<size_t>(i)])] = 1;
    }
  }
  std::vector<int64_t> a, b;
  for (int64_t i = 0; i < data.Size(); ++i) (second[static_cast<size_t>(i)] ? b : a).push_back(i);
  return {Select(data, a), Select(data, b)};
}

void SaveDetectorDataset(const DetectorDataset& data, const std::string& path) {
  ADVSHIELD_CHECK(data.obs.rows() == data.Size() &&
                  data.obs.cols() == static_cast<Eigen::Index>(data.obs_names.size()));
  h5::WriteFileAtomic(path, [&](const h5::Node& f) {
    f.SetAttr("format", std::string(kDatasetFormat));
    f.SetAttr("version", kDatasetVersion);
    f.SetAttr("env", data.env);
    f.SetAttr("obs_names", nlohmann::json(data.obs_names).dump());
    f.SetAttr("unsafe", data.UnsafeCount());
    const uint64_t n = static_cast<uint64_t>(data.Size()), d = static_cast<uint64_t>(data.obs.cols());
    f.Write("obs", std::vector<double>(data.obs.data(), data.obs.data() + data.obs.size()), {n, d});
    f.Write("labels", std::vector<int32_t>(data.labels.begin(), data.labels.end()), {n});
  });
}

DetectorDataset LoadDetectorDataset(const std::string& path) {
  const h5::Node f = h5::OpenFile(path);
  if (!f.HasAttr("format") || f.GetString("format") != kDatasetFormat) {
    ThrowInput(
        "'{}' is not an advshield detector dataset (attribute format != {}); make one with `advshield "
        "detector data`",
        path, kDatasetFormat);
  }
  const int64_t version = f.GetInt("version");
  if (version != kDatasetVersion) {
    ThrowInput("'{}' has detector-dataset version {}; this build reads version {}", path, version, kDatasetVersion);
  }
  DetectorDataset data;
  data.env = f.GetString("env");
  try {
    data.obs_names = nlohmann::json::parse(f.GetString("obs_names")).get<Names>();
  } catch (const nlohmann::json::exception&) {
    ThrowInput("'{}': attribute obs_names is not a JSON list of names", path);
  }
  std::vector<uint64_t> dims;
  const std::vector<double> obs = f.ReadDoubles("obs", &dims);
  const std::vector<int32_t> labels = f.ReadInts("labels");
  if (dims.size() != 2 || dims[1] != data.obs_names.size() || dims[0] != labels.size()) {
    ThrowInput("'{}' is inconsistent: obs is {} x {}, labels has {} entries and there are {} obs names", path,
               dims.empty() ? 0 : dims[0], dims.size() < 2 ? 0 : dims[1], labels.size(), data.obs_names.size());
  }
  data.obs =
      Eigen::Map<const RowMat>(obs.data(), static_cast<Eigen::Index>(dims[0]), static_cast<Eigen::Index>(dims[1]));
  if (!data.obs.allFinite()) ThrowInput("'{}': obs contains non-finite values", path);
  data.labels.assign(labels.begin(), labels.end());
  for (size_t i = 0; i < labels.size(); ++i) {
    if (labels[i] != kSafeLabel && labels[i] != kUnsafeLabel) {
      ThrowInput("'{}': label {} of row {} is neither {} (safe) nor {} (unsafe)", path, labels[i], i, kSafeLabel,
                 kUnsafeLabel);
    }
  }
  return data;
}

}  // namespace advshield
