// Tolerant reading of a run's metrics.json (schema: docs/run-directory.md). Absent sections
// or keys read as std::nullopt (a run that disabled a stage); present values of the wrong
// type are bad input (InputError naming the file and the key).
#pragma once

#include <nlohmann/json.hpp>

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace advshield::report {

/// A rate object {"count", "total", "rate", "ci95": [lo, hi]} (95% Clopper-Pearson).
/// Readers fill `rate` from count/total and the interval by Clopper-Pearson when absent.
struct RateValue {
  double rate = 0.0;   ///< Fraction in [0, 1] (NaN when total is 0 and no rate was given).
  int64_t count = -1;  ///< -1 when the object had no count.
  int64_t total = -1;  ///< -1 when the object had no total.
  double lo = 0.0;     ///< Interval low end; NaN when unknown.
  double hi = 0.0;     ///< Interval high end; NaN when unknown.
  /// True when count and total are known.
  bool HasCounts() const { return count >= 0 && total >= 0; }
  /// True when the interval is known.
  bool HasInterval() const;
};

/// Reads the metrics.json at `path`: InputError naming the file when it cannot be read, is
/// not JSON, is not an object, or lacks the "system" section.
nlohmann::json ReadMetricsFile(const std::string& path);

/// A read-only view of a JSON object with dotted-path accessors ("attacks.bo.count").
/// `source` (a file name) and `prefix` (the path of `node` inside the file, e.g.
/// "c_sweep[3]") only go into error messages. The node must outlive the view.
class JsonView {
 public:
  /// Views `node`; errors name `source` and keys as `prefix.key`.
  JsonView(const nlohmann::json& node, std::string source, std::string prefix = "");

  /// The value at a dotted path, or nullptr when any part is absent or null.
  const nlohmann::json* Find(std::string_view path) const;
  /// True when Find(path) is not null.
  bool Has(std::string_view path) const { return Find(path) != nullptr; }
  /// A view of the object at `path` (InputError when present but not an object).
  std::optional<JsonView> Object(std::string_view path) const;
  /// A number, or one of the strings "inf", "-inf", "nan".
  std::optional<double> Number(std::string_view path) const;
  /// An integral number (InputError when fractional).
  std::optional<int64_t> Integer(std::string_view path) const;
  /// A string.
  std::optional<std::string> String(std::string_view path) const;
  /// A boolean.
  std::optional<bool> Bool(std::string_view path) const;
  /// A rate object (InputError when count > total or counts are negative).
  std::optional<RateValue> Rate(std::string_view path) const;
  /// The viewed node itself as a rate object (InputError as for Rate).
  RateValue AsRate() const;
  /// The whole viewed node.
  const nlohmann::json& node() const { return *node_; }
  /// The name used for `path` in messages ("prefix.path").
  std::string Where(std::string_view path) const;
  /// The file name given at construction.
  const std::string& source() const { return source_; }
  /// Throws InputError "<source>: <where> is <value>, expected <expected>".
  [[noreturn]] void Fail(std::string_view path, const nlohmann::json& value, std::string_view expected) const;

 private:
  const nlohmann::json* node_;
  std::string source_;
  std::string prefix_;
};

/// A number that may be stored as the strings "inf", "-inf", "nan"; nullopt for other types.
std::optional<double> JsonToNumber(const nlohmann::json& j);

}  // namespace advshield::report
