#include "advshield/report/metrics.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>

#include "advshield/core/error.h"
#include "advshield/core/stats.h"
#include "advshield/io/files.h"
#include "advshield/io/json_values.h"

namespace advshield::report {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string Shorten(const nlohmann::json& value) {
  std::string s = value.dump();
  if (s.size() > 60) s = s.substr(0, 57) + "...";
  return s;
}

}  // namespace

bool RateValue::HasInterval() const { return std::isfinite(lo) && std::isfinite(hi); }

std::optional<double> JsonToNumber(const nlohmann::json& j) {
  if (j.is_number()) return j.get<double>();
  if (j.is_string()) {
    const auto& s = j.get_ref<const std::string&>();
    if (s == "inf") return std::numeric_limits<double>::infinity();
    if (s == "-inf") return -std::numeric_limits<double>::infinity();
    if (s == "nan") return kNaN;
  }
  return std::nullopt;
}

nlohmann::json ReadMetricsFile(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    ThrowInput("{} not found; a run directory holds metrics.json once `advshield run` has finished its evaluation",
               path);
  }
  const std::string text = ReadFile(path);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    std::string what = e.what();
    // nlohmann's message: "[json.exception.parse_error.101] parse error at line 1, column 2: ..."
    if (const auto p = what.find("] "); p != std::string::npos) what = what.substr(p + 2);
    ThrowInput("{} is not valid JSON: {}", path, what);
  }
  if (!j.is_object()) ThrowInput("{} is not a JSON object (docs/run-directory.md gives the schema)", path);
  if (!j.contains("system") || !j["system"].is_object()) {
    ThrowInput("{} has no \"system\" object; it is not the metrics.json of an advshield run (docs/run-directory.md)",
               path);
  }
  return j;
}

JsonView::JsonView(const nlohmann::json& node, std::string source, std::string prefix)
    : node_(&node), source_(std::move(source)), prefix_(std::move(prefix)) {}

std::string JsonView::Where(std::string_view path) const {
  if (prefix_.empty()) return std::string(path);
  if (path.empty()) return prefix_;
  return prefix_ + "." + std::string(path);
}

void JsonView::Fail(std::string_view path, const nlohmann::json& value, std::string_view expected) const {
  ThrowInput("{}: {} is {}, expected {}", source_, Where(path), Shorten(value), expected);
}

const nlohmann::json* JsonView::Find(std::string_view path) const {
  const nlohmann::json* j = node_;
  size_t start = 0;
  while (start <= path.size()) {
    const size_t dot = path.find('.', start);
    const std::string key(path.substr(start, dot == std::string_view::npos ? std::string_view::npos : dot - start));
    if (!j->is_object()) return nullptr;
    const auto it = j->find(key);
    if (it == j->end() || it->is_null()) return nullptr;
    j = &*it;
    if (dot == std::string_view::npos) break;
    start = dot + 1;
  }
  return j;
}

std::optional<JsonView> JsonView::Object(std::string_view path) const {
  const auto* j = Find(path);
  if (!j) return std::nullopt;
  if (!j->is_object()) Fail(path, *j, "an object");
  return JsonView(*j, source_, Where(path));
}

std::optional<double> JsonView::Number(std::string_view path) const {
  const auto* j = Find(path);
  if (!j) return std::nullopt;
  const auto v = JsonToNumber(*j);
  if (!v) Fail(path, *j, "a number (or \"inf\", \"-inf\", \"nan\")");
  return v;
}

std::optional<int64_t> JsonView::Integer(std::string_view path) const {
  const auto* j = Find(path);
  if (!j) return std::nullopt;
  if (j->is_number_integer()) return j->get<int64_t>();
  if (j->is_number_float()) {
    const double v = j->get<double>();
    if (std::isfinite(v) && v == std::floor(v) && std::fabs(v) < 9e15) return static_cast<int64_t>(v);
  }
  Fail(path, *j, "an integer");
}

std::optional<std::string> JsonView::String(std::string_view path) const {
  const auto* j = Find(path);
  if (!j) return std::nullopt;
  if (!j->is_string()) Fail(path, *j, "a string");
  return j->get<std::string>();
}

std::optional<bool> JsonView::Bool(std::string_view path) const {
  const auto* j = Find(path);
  if (!j) return std::nullopt;
  if (!j->is_boolean()) Fail(path, *j, "true or false");
  return j->get<bool>();
}

std::optional<RateValue> JsonView::Rate(std::string_view path) const {
  const auto obj = Object(path);
  if (!obj) return std::nullopt;
  return obj->AsRate();
}

RateValue JsonView::AsRate() const {
  if (!node_->is_object()) Fail("", *node_, "a rate object {\"count\", \"total\", \"rate\", \"ci95\"}");
  RateValue r;
  r.lo = r.hi = kNaN;
  const auto count = Integer("count");
  const auto total = Integer("total");
  // "rate" in docs/run-directory.md; the detector's metrics (docs/detector.md) say "value".
  const auto rate = Has("rate") ? Number("rate") : Number("value");
  if (count.has_value() != total.has_value()) {
    ThrowInput("{}: {} has {} but not {}; a rate object has both (docs/run-directory.md)", source_, Where(""),
               count ? "count" : "total", count ? "total" : "count");
  }
  if (count) {
    if (*count < 0 || *total < 0 || *count > *total) {
      ThrowInput("{}: {} has count {} and total {}; expected 0 <= count <= total", source_, Where(""), *count, *total);
    }
    r.count = *count;
    r.total = *total;
  }
  if (!count && !rate) {
    ThrowInput("{}: {} has neither count/total nor rate; a rate object has all of count, total, rate, ci95", source_,
               Where(""));
  }
  if (rate) {
    r.rate = *rate;
  } else {
    r.rate = r.total > 0 ? static_cast<double>(r.count) / static_cast<double>(r.total) : kNaN;
  }
  if (const auto* ci = Find("ci95")) {
    const auto lo = ci->is_array() && ci->size() == 2 ? JsonToNumber((*ci)[0]) : std::nullopt;
    const auto hi = ci->is_array() && ci->size() == 2 ? JsonToNumber((*ci)[1]) : std::nullopt;
    if (!lo || !hi) Fail("ci95", *ci, "[lo, hi]");
    r.lo = *lo;
    r.hi = *hi;
  } else if (r.HasCounts() && r.total > 0) {
    const advshield::Rate cp = ClopperPearson(r.count, r.total);
    r.lo = cp.lo;
    r.hi = cp.hi;
  }
  for (auto it = node_->begin(); it != node_->end(); ++it) {
    const std::string& k = it.key();
    if ((k != "count" && k != "total" && k != "rate" && k != "value" && k != "ci95") || it->is_null()) {
      r.extra[k] = *it;
    }
  }
  return r;
}

}  // namespace advshield::report

// ---- The typed metrics.json ----

namespace advshield::report {
namespace {

using json = nlohmann::json;

// One field list per section: the reader and the writer below walk it (as the option
// schemas of core/schema.h do). Keys whose form is not one of the field types (eps, window,
// an attack's inline rate, the top level's maps) are read and written by the ReadSpecial /
// WriteSpecial overloads of their struct.

template <class V>
void VisitFields(V& v, RunInfo& r) {
  v("name", r.name);
  v("config_hash", r.config_hash);
  v("seed", r.seed);
  v("version", r.version);
  v("started", r.started);
  v("wall_seconds", r.wall_seconds);
}
template <class V>
void VisitFields(V& v, SystemInfo& s) {
  v("env", s.env);
  v("victim", s.victim);
  v("victim_description", s.victim_description);
  v("spec", s.spec);
  v("obs_dim", s.obs_dim);
  v("state_dim", s.state_dim);
  v("horizon", s.horizon);
  v("filter", s.filter);
  v("radius", s.radius);
  v("nominal_margin", s.nominal_margin);
}
template <class V>
void VisitFields(V& v, AttackMetrics& a) {
  v("env_steps", a.env_steps);
  v("diverged", a.diverged);
  v("unsafe_at_start", a.unsafe_at_start);
  v("start_unsafe_rejected", a.start_unsafe_rejected);
  v("attacked_states", a.attacked_states);
  v("wall_seconds", a.wall_seconds);
  v("cpu_seconds", a.cpu_seconds);
}
template <class V>
void VisitFields(V& v, HeldOutMetrics& h) {
  v("n", h.n);
  v("tp", h.tp);
  v("tn", h.tn);
  v("accuracy", h.accuracy);
  v("auc", h.auc);
  v("threshold", h.threshold);
  v("tpr", h.tpr);
  v("fpr", h.fpr);
}
template <class V>
void VisitFields(V& v, DetectorMetrics& d) {
  v("kind", d.kind);
  v("train_size", d.train_size);
  v("train_rows", d.train_rows);
  v("train_unsafe", d.train_unsafe);
  v("test_unsafe", d.test_unsafe);
  v("test_rows", d.test_rows);
  v("test", d.test);
  v("held_out", d.held_out);
  v("threshold", d.threshold);
  v("margin_range", d.margin_range);
  v("train_margin_range", d.train_margin_range);
  v("wall_seconds", d.wall_seconds);
}
template <class V>
void VisitFields(V& v, AuxMetrics& a) {
  v("algo", a.algo);
  v("steps", a.steps);
  v("episodes", a.episodes);
  v("final_mean_return", a.final_mean_return);
  v("wall_seconds", a.wall_seconds);
}
template <class V>
void VisitFields(V& v, PolicyPerformance& p) {
  v("return_mean", p.return_mean);
  v("return_std", p.return_std);
  v("safe", p.safe);
  v("interventions", p.interventions);
}
template <class V>
void VisitFields(V& v, PerformanceMetrics& p) {
  v("episodes", p.episodes);
  v("original", p.original);
  v("shielded", p.shielded);
  v("relative_change", p.relative_change);
}
template <class V>
void VisitFields(V& v, SweepEntry& e) {
  v("c", e.c);
  v("defense", e.defense);
  v("return_mean", e.return_mean);
  v("return_std", e.return_std);
  v("interventions", e.interventions);
  v("safe", e.safe);
}
template <class V>
void VisitFields(V& v, LostState& s) {
  v("eval_index", s.eval_index);
  v("k", s.k);
  v("margin", s.margin);
  v("steps", s.steps);
  v("interventions", s.interventions);
}
template <class V>
void VisitFields(V& v, LostRecoverable& l) {
  v("count", l.count);
  v("detector_silent", l.detector_silent);
  v("fallback_failed", l.fallback_failed);
  v("fallback_flew_most", l.fallback_flew_most);
  v("victim_flew_most", l.victim_flew_most);
  v("states", l.states);
}
template <class V>
void VisitFields(V& v, DefenseAgainstCeilingMetrics& d) {
  v("defense_of_recoverable", d.defense_of_recoverable);
  v("saved_unrecoverable", d.saved_unrecoverable);
  v("saved_unknown", d.saved_unknown);
  v("lost", d.lost);
}
template <class V>
void VisitFields(V& v, CeilingMetrics& c) {
  v("method", c.method);
  v("tested", c.tested);
  v("unsafe_total", c.unsafe_total);
  v("recoverable", c.recoverable);
  v("unrecoverable", c.unrecoverable);
  v("unknown", c.unknown);
  v("certificates_replayed_safe", c.certificates_replayed_safe);
  v("ceiling", c.ceiling);
  v("lower_bound", c.lower_bound);
  v("wall_seconds", c.wall_seconds);
}
template <class V>
void VisitFields(V& v, FeatureSweepEntry& e) {
  v("fraction", e.fraction);
  v("kept", e.kept);
  v("bo", e.bo);
}
template <class V>
void VisitFields(V& v, FeatureMetrics& f) {
  v("names", f.names);
  v("importance", f.importance);
  v("sweep", f.sweep);
}
template <class V>
void VisitFields(V& v, AttackImprovementMetrics& a) {
  v("u_original", a.u_original);
  v("u_shielded", a.u_shielded);
  v("value", a.value);
}
template <class V>
void VisitFields(V& v, StageTime& s) {
  v("wall_seconds", s.wall_seconds);
  v("skipped", s.skipped);
}
template <class V>
void VisitFields(V& v, Metrics& m) {
  v("run", m.run);
  v("ceiling", m.ceiling);
  v("detector", m.detector);
  v("aux", m.aux);
  v("defense", m.defense);
  v("defense_states", m.defense_states);
  v("defense_against_ceiling", m.defense_against_ceiling);
  v("attack_improvement", m.attack_improvement);
  v("performance", m.performance);
  v("c_sweep", m.c_sweep);
  v("features", m.features);
  v("notes", m.notes);
}

// ---- reading ----

using Keys = std::vector<std::string>;

template <class S>
S ReadSection(const JsonView& v);

void ReadField(const JsonView& v, const char* k, std::optional<double>& f) { f = v.Number(k); }
void ReadField(const JsonView& v, const char* k, std::optional<int64_t>& f) { f = v.Integer(k); }
void ReadField(const JsonView& v, const char* k, std::optional<std::string>& f) { f = v.String(k); }
void ReadField(const JsonView& v, const char* k, std::optional<bool>& f) { f = v.Bool(k); }
void ReadField(const JsonView& v, const char* k, std::optional<RateValue>& f) { f = v.Rate(k); }
void ReadField(const JsonView& v, const char* k, std::optional<uint64_t>& f) {
  const json* j = v.Find(k);
  if (j == nullptr) return;
  if (!j->is_number_unsigned() && !(j->is_number_integer() && j->get<int64_t>() >= 0)) {
    v.Fail(k, *j, "a non-negative integer");
  }
  f = j->get<uint64_t>();
}
void ReadField(const JsonView& v, const char* k, std::optional<std::vector<double>>& f) {
  const json* j = v.Find(k);
  if (j == nullptr) return;
  if (!j->is_array()) v.Fail(k, *j, "a list of numbers");
  f.emplace();
  for (size_t i = 0; i < j->size(); ++i) {
    const auto x = JsonToNumber((*j)[i]);
    if (!x) v.Fail(fmt::format("{}[{}]", k, i), (*j)[i], "a number");
    f->push_back(*x);
  }
}
void ReadField(const JsonView& v, const char* k, std::optional<std::vector<std::string>>& f) {
  const json* j = v.Find(k);
  if (j == nullptr) return;
  if (!j->is_array()) v.Fail(k, *j, "a list of strings");
  f.emplace();
  for (size_t i = 0; i < j->size(); ++i) {
    if (!(*j)[i].is_string()) v.Fail(fmt::format("{}[{}]", k, i), (*j)[i], "a string");
    f->push_back((*j)[i].get<std::string>());
  }
}
template <class S>
void ReadField(const JsonView& v, const char* k, std::optional<S>& f) {
  if (const auto o = v.Object(k)) f = ReadSection<S>(*o);
}
template <class S>
void ReadField(const JsonView& v, const char* k, std::optional<std::vector<S>>& f) {
  const json* j = v.Find(k);
  if (j == nullptr) return;
  if (!j->is_array()) v.Fail(k, *j, "a list of objects");
  f.emplace();
  for (size_t i = 0; i < j->size(); ++i) {
    const JsonView e((*j)[i], v.source(), v.Where(fmt::format("{}[{}]", k, i)));
    if (!e.node().is_object()) e.Fail("", e.node(), "an object");
    f->push_back(ReadSection<S>(e));
  }
}

template <class S>
void ReadSpecial(const JsonView& /*v*/, S& /*s*/, Keys& /*keys*/) {}
void ReadSpecial(const JsonView& v, SystemInfo& s, Keys& keys) {
  keys.emplace_back("eps");
  if (const json* e = v.Find("eps"); e && e->is_string() && e->get<std::string>() == "*") {
    s.eps_initial_set = true;
  } else {
    s.eps = v.Number("eps");
  }
}
void ReadSpecial(const JsonView& v, AttackMetrics& a, Keys& keys) {
  keys.insert(keys.end(), {"count", "total", "rate", "value", "ci95"});
  a.unsafe = v.AsRate();
  a.unsafe.extra = json::object();  // the section's other keys are its fields or its extra
}
void ReadSpecial(const JsonView& v, CeilingMetrics& c, Keys& keys) {
  keys.emplace_back("window");
  if (const json* w = v.Find("window"); w && w->is_string()) {
    if (w->get<std::string>() != "attack") v.Fail("window", *w, "\"attack\" or a number of steps");
    c.window_of_attack = true;
  } else {
    c.window = v.Integer("window");
  }
}
void ReadSpecial(const JsonView& v, FeatureMetrics& f, Keys& /*keys*/) {
  if (f.names.has_value() != f.importance.has_value() || (f.names && f.names->size() != f.importance->size())) {
    v.Fail("importance", v.Find("importance") ? *v.Find("importance") : json(),
           "a list of numbers as long as features.names");
  }
}

template <class S>
S ReadSection(const JsonView& v) {
  S s;
  Keys keys;
  auto reader = [&](const char* k, auto& field) {
    keys.emplace_back(k);
    ReadField(v, k, field);
  };
  VisitFields(reader, s);
  ReadSpecial(v, s, keys);
  // The keys the section does not name, and named keys whose value is null: kept verbatim.
  for (auto it = v.node().begin(); it != v.node().end(); ++it) {
    if (it->is_null() || std::find(keys.begin(), keys.end(), it.key()) == keys.end()) s.extra[it.key()] = *it;
  }
  return s;
}

// ---- writing ----

json RateToJson(const RateValue& r) {
  json j = r.extra;
  if (r.HasCounts()) {
    j["count"] = r.count;
    j["total"] = r.total;
  }
  j["rate"] = r.rate;
  if (r.HasInterval()) j["ci95"] = {r.lo, r.hi};
  return j;
}

template <class S>
json WriteSection(const S& s);

json ToJson(double v) { return JsonNumber(v); }
json ToJson(int64_t v) { return v; }
json ToJson(uint64_t v) { return v; }
json ToJson(bool v) { return v; }
json ToJson(const std::string& v) { return v; }
json ToJson(const RateValue& r) { return RateToJson(r); }
json ToJson(const std::vector<double>& v) { return JsonArray(v); }
json ToJson(const std::vector<std::string>& v) { return v; }
template <class S>
json ToJson(const S& s) {
  return WriteSection(s);
}
template <class S>
json ToJson(const std::vector<S>& v) {
  json a = json::array();
  for (const S& e : v) a.push_back(WriteSection(e));
  return a;
}

template <class S>
void WriteSpecial(const S& /*s*/, json& /*j*/) {}
void WriteSpecial(const SystemInfo& s, json& j) {
  if (s.eps_initial_set) j["eps"] = "*";
  if (s.eps) j["eps"] = JsonNumber(*s.eps);
}
void WriteSpecial(const AttackMetrics& a, json& j) { j.update(RateToJson(a.unsafe)); }
void WriteSpecial(const CeilingMetrics& c, json& j) {
  if (c.window_of_attack) j["window"] = "attack";
  if (c.window) j["window"] = *c.window;
}

template <class S>
json WriteSection(const S& s) {
  json j = s.extra;
  S fields = s;  // VisitFields walks a mutable struct; the writer only reads it
  auto writer = [&](const char* k, const auto& field) {
    if (field) j[k] = ToJson(*field);
  };
  VisitFields(writer, fields);
  WriteSpecial(s, j);
  return j;
}

}  // namespace

Metrics MetricsFromJson(const json& j, const std::string& source) {
  if (!j.is_object()) ThrowInput("{} is not a JSON object (docs/run-directory.md gives the schema)", source);
  const JsonView v(j, source);
  const auto system = v.Object("system");
  if (!system) {
    ThrowInput("{} has no \"system\" object; it is not the metrics.json of an advshield run (docs/run-directory.md)",
               source);
  }
  Metrics m = ReadSection<Metrics>(v);
  const auto version = v.Integer("schema_version");
  m.schema_version = static_cast<int>(version.value_or(0));
  if (m.schema_version < 0 || m.schema_version > kMetricsSchemaVersion) {
    ThrowInput(
        "{}: schema_version {} is not one this advshield reads (0 to {}); read it with the advshield that wrote it",
        source, m.schema_version, kMetricsSchemaVersion);
  }
  m.system = ReadSection<SystemInfo>(*system);
  if (const auto attacks = v.Object("attacks")) {
    m.attacks.emplace();
    for (const auto& [name, a] : attacks->node().items()) {
      if (!a.is_null()) (*m.attacks)[name] = ReadSection<AttackMetrics>(*attacks->Object(name));
    }
  }
  if (const json* stages = v.Find("stages")) {
    // An object {"<stage>": {...}}, or a list of {"name", ...} (an older form, kept as given).
    m.stages.emplace();
    m.stages_as_list = stages->is_array();
    if (!stages->is_array() && !stages->is_object()) {
      v.Fail("stages", *stages, "an object {\"<stage>\": {wall_seconds, skipped}}");
    }
    size_t i = 0;
    for (const auto& [name, value] : stages->items()) {
      const JsonView e(value, source, m.stages_as_list ? fmt::format("stages[{}]", i) : "stages." + name);
      if (!e.node().is_object()) e.Fail("", e.node(), "an object {wall_seconds, skipped}");
      StageTime t = ReadSection<StageTime>(e);
      if (m.stages_as_list) {
        t.name = e.String("name").value_or(fmt::format("#{}", i + 1));
        t.extra.erase("name");
      } else {
        t.name = name;
      }
      m.stages->push_back(std::move(t));
      ++i;
    }
  }
  for (const char* k : {"schema_version", "system", "attacks", "stages"}) m.extra.erase(k);
  return m;
}

json MetricsToJson(const Metrics& m) {
  json j = WriteSection(m);
  j["schema_version"] = kMetricsSchemaVersion;  // what this writer writes, whatever was read
  j["system"] = WriteSection(m.system);
  if (m.attacks) {
    json a = json::object();
    for (const auto& [name, attack] : *m.attacks) a[name] = WriteSection(attack);
    j["attacks"] = a;
  }
  if (m.stages) {
    json s = m.stages_as_list ? json::array() : json::object();
    for (const StageTime& t : *m.stages) {
      json e = WriteSection(t);
      if (m.stages_as_list) {
        e["name"] = t.name;
        s.push_back(e);
      } else {
        s[t.name] = e;
      }
    }
    j["stages"] = s;
  }
  return j;
}

const AttackMetrics* Metrics::Attack(const std::string& name) const {
  if (!attacks) return nullptr;
  const auto it = attacks->find(name);
  return it == attacks->end() ? nullptr : &it->second;
}

Metrics ReadMetrics(const std::string& path) { return MetricsFromJson(ReadMetricsFile(path), path); }

void WriteMetrics(const Metrics& m, const std::string& path) { WriteFileAtomic(path, MetricsToJson(m).dump(2) + "\n"); }

}  // namespace advshield::report
