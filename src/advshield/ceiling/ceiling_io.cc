// HDF5 storage of a CeilingResult (schema in docs/ceiling.md).
#include "advshield/ceiling/ceiling.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include "advshield/core/error.h"
#include "advshield/io/hdf5.h"

namespace advshield {

namespace {

constexpr const char* kFormat = "advshield.ceiling";
constexpr int64_t kVersion = 1;

}  // namespace

void SaveCeiling(const CeilingResult& r, const std::string& path) {
  h5::WriteFileAtomic(path, [&](const h5::Node& f) {
    f.SetAttr("format", std::string(kFormat));
    f.SetAttr("version", kVersion);
    f.SetAttr("method", r.method);
    f.SetAttr("env", r.env);
    f.SetAttr("policy", r.policy);
    f.SetAttr("spec", r.spec);
    f.SetAttr("unsafe_total", r.unsafe_total);
    f.SetAttr("window_option", static_cast<int64_t>(r.window_option));
    f.SetAttr("wall_seconds", r.wall_seconds);
    f.SetAttr("resumed_states", r.resumed_states);
    f.SetAttr("settings", r.settings.dump());
    const auto n = static_cast<uint64_t>(r.states.size());
    std::vector<int32_t> index, k, window;
    std::vector<uint8_t> label, exact;
    std::vector<double> margin, replay, work, offsets{0.0}, actions;
    std::vector<int32_t> plan_base;
    int64_t cols = 0;
    // Plans: one row per state, NaN where the state has none.
    size_t plan_size = 0;
    for (const Vec& p : r.plans) plan_size = std::max(plan_size, static_cast<size_t>(p.size()));
    std::vector<double> plans;
    for (size_t s = 0; s < r.states.size(); ++s) {
      const CeilingState& st = r.states[s];
      index.push_back(static_cast<int32_t>(st.eval_index));
      k.push_back(st.k);
      window.push_back(st.window);
      label.push_back(static_cast<uint8_t>(st.label));
      exact.push_back(st.exact_checked ? 1 : 0);
      margin.push_back(st.margin);
      replay.push_back(st.replay_robustness);
      work.push_back(static_cast<double>(st.work));
      const RowMat& c = r.certificates[s];
      if (c.rows() > 0) cols = c.cols();
      actions.insert(actions.end(), c.data(), c.data() + c.size());
      offsets.push_back(offsets.back() + static_cast<double>(c.rows()));
      plan_base.push_back(st.plan_base);
      const Vec* p = s < r.plans.size() && r.plans[s].size() > 0 ? &r.plans[s] : nullptr;
      ADVSHIELD_CHECK(p == nullptr || static_cast<size_t>(p->size()) == plan_size);
      for (size_t d = 0; d < plan_size; ++d) {
        plans.push_back(p != nullptr ? (*p)[static_cast<Eigen::Index>(d)] : std::numeric_limits<double>::quiet_NaN());
      }
    }
    f.Write("eval_index", index, {n});
    f.Write("k", k, {n});
    f.Write("window", window, {n});
    f.Write("label", label, {n});
    f.Write("exact_checked", exact, {n});
    f.Write("margin", margin, {n});
    f.Write("replay_robustness", replay, {n});
    f.Write("work", work, {n});
    if (r.obs.rows() == static_cast<Eigen::Index>(n) && r.obs.cols() > 0) {
      f.Write("obs", std::vector<double>(r.obs.data(), r.obs.data() + r.obs.size()),
              {n, static_cast<uint64_t>(r.obs.cols())});
    }
    if (r.starts.rows() == static_cast<Eigen::Index>(n) && r.starts.cols() > 0) {
      f.Write("start_sim", std::vector<double>(r.starts.data(), r.starts.data() + r.starts.size()),
              {n, static_cast<uint64_t>(r.starts.cols())});
    }
    const h5::Node g = f.CreateGroup("certificates");
    g.Write("offsets", offsets, {n + 1});
    g.SetAttr("action_dim", cols);
    const auto rows = static_cast<uint64_t>(offsets.back());
    g.Write("actions", actions, {rows, static_cast<uint64_t>(cols)});
    if (plan_size > 0) {
      g.Write("plans", plans, {n, static_cast<uint64_t>(plan_size)});
      g.Write("plan_base", plan_base, {n});
    }
  });
}

CeilingResult LoadCeiling(const std::string& path) {
  const h5::Node f = h5::OpenFile(path);
  if (!f.HasAttr("format") || f.GetString("format") != kFormat) {
    ThrowInput("'{}' is not an advshield ceiling file (written by 'advshield ceiling' or the ceiling stage)", path);
  }
  if (f.GetInt("version") != kVersion) {
    ThrowInput("'{}' has ceiling format version {}; this build reads version {}", path, f.GetInt("version"), kVersion);
  }
  CeilingResult r;
  r.method = f.GetString("method");
  r.env = f.GetString("env");
  r.policy = f.GetString("policy");
  r.spec = f.GetString("spec");
  r.unsafe_total = f.GetInt("unsafe_total");
  r.window_option = static_cast<int>(f.GetInt("window_option"));
  r.wall_seconds = f.GetDouble("wall_seconds");
  r.resumed_states = f.HasAttr("resumed_states") ? f.GetInt("resumed_states") : 0;  // since session 19
  try {
    r.settings = nlohmann::json::parse(f.GetString("settings"));
  } catch (const nlohmann::json::exception&) {
    ThrowInput("'{}': attribute 'settings' is not JSON", path);
  }
  const auto index = f.ReadInts("eval_index"), k = f.ReadInts("k"), window = f.ReadInts("window");
  const auto label = f.ReadBytes("label"), exact = f.ReadBytes("exact_checked");
  const auto margin = f.ReadDoubles("margin"), replay = f.ReadDoubles("replay_robustness"),
             work = f.ReadDoubles("work");
  const h5::Node g = f.OpenGroup("certificates");
  const auto offsets = g.ReadDoubles("offsets");
  std::vector<uint64_t> dims;
  const auto actions = g.ReadDoubles("actions", &dims);
  const size_t n = index.size();
  for (size_t len : {k.size(), window.size(), label.size(), exact.size(), margin.size(), replay.size(), work.size()}) {
    if (len != n) ThrowInput("'{}': the per-state datasets have different lengths ({} and {})", path, n, len);
  }
  if (offsets.size() != n + 1 || dims.size() != 2 || offsets.front() != 0.0 ||
      offsets.back() != static_cast<double>(dims[0])) {
    ThrowInput("'{}': certificates/offsets does not match certificates/actions", path);
  }
  const auto cols = static_cast<Eigen::Index>(dims[1]);
  for (size_t s = 0; s < n; ++s) {
    if (label[s] > 2) ThrowInput("'{}': label {} of state {} is not 0, 1 or 2", path, label[s], s);
    if (s > 0 && index[s] <= index[s - 1]) ThrowInput("'{}': eval_index is not increasing at state {}", path, s);
    if (index[s] < 0 || k[s] < 0 || k[s] > INT32_MAX || window[s] < 0 || window[s] > INT32_MAX) {
      ThrowInput("'{}': state {} has eval_index {}, k {}, window {}; each must be >= 0", path, s, index[s], k[s],
                 window[s]);
    }
    CeilingState st;
    st.eval_index = index[s];
    st.k = k[s];
    st.window = window[s];
    st.label = static_cast<RecoveryLabel>(label[s]);
    st.exact_checked = exact[s] != 0;
    st.margin = margin[s];
    st.replay_robustness = replay[s];
    if (!(work[s] >= 0.0 && work[s] <= 9e15)) ThrowInput("'{}': work {} of state {} is not a count", path, work[s], s);
    st.work = static_cast<int64_t>(work[s]);
    r.states.push_back(st);
    // Row offsets into certificates/actions: whole numbers in [0, rows], non-decreasing.
    const double rows = static_cast<double>(dims[0]);
    for (const double o : {offsets[s], offsets[s + 1]}) {
      if (!(o >= 0.0 && o <= rows && o == std::floor(o))) {
        ThrowInput("'{}': certificates/offsets has {} at state {}, not a row of certificates/actions", path, o, s);
      }
    }
    const auto a = static_cast<Eigen::Index>(offsets[s]), b = static_cast<Eigen::Index>(offsets[s + 1]);
    if (b < a) ThrowInput("'{}': certificates/offsets decreases at state {}", path, s);
    RowMat c(b - a, cols);
    std::copy(actions.begin() + a * cols, actions.begin() + b * cols, c.data());
    r.certificates.push_back(std::move(c));
  }
  if (f.Has("obs")) {
    std::vector<uint64_t> obs_dims;
    const auto obs = f.ReadDoubles("obs", &obs_dims);
    if (obs_dims.size() != 2 || obs_dims[0] != n) ThrowInput("'{}': obs must have a row per state ({})", path, n);
    r.obs = Eigen::Map<const RowMat>(obs.data(), static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(obs_dims[1]));
  }
  if (f.Has("start_sim")) {
    std::vector<uint64_t> dims_s;
    const auto starts = f.ReadDoubles("start_sim", &dims_s);
    if (dims_s.size() != 2 || dims_s[0] != n) ThrowInput("'{}': start_sim must have a row per state ({})", path, n);
    r.starts =
        Eigen::Map<const RowMat>(starts.data(), static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(dims_s[1]));
  }
  r.plans.resize(n);
  if (g.Has("plans")) {
    std::vector<uint64_t> plan_dims;
    const auto plans = g.ReadDoubles("plans", &plan_dims);
    const auto plan_base = g.ReadInts("plan_base");
    if (plan_dims.size() != 2 || plan_dims[0] != n || plan_base.size() != n) {
      ThrowInput("'{}': certificates/plans and plan_base must have a row per state ({})", path, n);
    }
    const auto size = static_cast<Eigen::Index>(plan_dims[1]);
    for (size_t s = 0; s < n; ++s) {
      const double* row = plans.data() + s * plan_dims[1];
      if (std::isnan(row[0])) continue;
      if (plan_base[s] < 0 || r.certificates[s].rows() == 0) {
        ThrowInput("'{}': state {} has a plan but no certificate or base", path, s);
      }
      r.plans[s] = Eigen::Map<const Vec>(row, size);
      r.states[s].plan_base = static_cast<int>(plan_base[s]);
    }
  }
  return r;
}

}  // namespace advshield
