#include "advshield/report/metrics.h"

#include <cmath>
#include <filesystem>
#include <limits>

#include "advshield/core/error.h"
#include "advshield/core/stats.h"
#include "advshield/io/files.h"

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
  return r;
}

}  // namespace advshield::report
