// One declaration per option set (docs/architecture.md "Option schemas"). The module that
// owns an options struct writes, next to it,
//
//   template <class V> void VisitFields(V& v, SamplingOptions& o) {
//     v("samples", o.samples, "candidates per iteration", schema::AtLeast(1));
//     ...
//   }
//
// and every reader and writer of those options walks that one list: the strict YAML loader
// and the effective config (io/yaml_schema.h), the CLI flags (apps/advshield/cli_schema.h),
// the stage-key JSON (io/json_schema.h) and validation (here). A default lives only in the
// struct's initialiser.
// A visitor is any callable taking (name, field&, help, rule) for the field types used:
// bool, int, int64_t, uint64_t, double, std::string, and lists of int, double and std::string.
#pragma once

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "advshield/core/error.h"

namespace advshield::schema {

/// A constraint on one field; `what` completes "'name' must ..." in errors. The default
/// accepts every value.
struct Rule {
  Rule(std::string what_ = {}, std::function<bool(double)> number_ = {}, std::vector<std::string> one_of_ = {},
       size_t min_size_ = 0)
      : what(std::move(what_)), number(std::move(number_)), one_of(std::move(one_of_)), min_size(min_size_) {}
  std::string what;                    ///< e.g. "be >= 1"; empty = no constraint.
  std::function<bool(double)> number;  ///< For numeric fields (ints are converted).
  std::vector<std::string> one_of;     ///< For string fields: the accepted values.
  size_t min_size = 0;                 ///< For lists: the fewest entries (each entry is checked).
  /// Stage keys (io/json_schema.h ToKeyJson) leave the field out while it has this value,
  /// spelt as fmt prints it ("0", "false", "gp-ei"): the value with which the code behaves as
  /// it did before the field existed, so the keys of earlier runs stay valid. Empty = always
  /// keyed.
  std::optional<std::string> unkeyed_at;
  /// This rule, with the field left out of stage keys at `value`.
  Rule UnkeyedAt(std::string value) const {
    Rule r = *this;
    r.unkeyed_at = std::move(value);
    return r;
  }
};

/// No constraint; the field is left out of stage keys at `value` (Rule::unkeyed_at).
inline Rule UnkeyedAt(std::string value) { return Rule{}.UnkeyedAt(std::move(value)); }

template <class T>
struct IsList : std::false_type {};
template <class T>
struct IsList<std::vector<T>> : std::true_type {};

/// value >= lo.
inline Rule AtLeast(double lo) {
  return {fmt::format("be >= {}", lo), [lo](double x) { return x >= lo; }, {}};
}
/// value > lo.
inline Rule Above(double lo) {
  return {fmt::format("be > {}", lo), [lo](double x) { return x > lo; }, {}};
}
/// -1 (meaning `minus_one_means`) or > 0.
inline Rule MinusOneOrPositive(const char* minus_one_means) {
  return {fmt::format("be -1 ({}) or > 0", minus_one_means), [](double x) { return x == -1 || x > 0; }, {}};
}
/// One of `values`.
inline Rule OneOf(std::vector<std::string> values) {
  std::string list;
  for (const auto& v : values) list += (list.empty() ? "" : ", ") + v;
  return {"be one of " + list, {}, std::move(values)};
}

/// A list of at least one entry, each satisfying `each` (e.g. NonEmptyList(Above(0))).
inline Rule NonEmptyList(Rule each) {
  const std::string condition = each.what.starts_with("be ") ? each.what.substr(3) : each.what;
  each.what = condition.empty() ? "be a non-empty list" : "be a non-empty list with every entry " + condition;
  each.min_size = 1;
  return each;
}

/// True iff `value` satisfies `rule` (for a list: its size and every entry).
template <class T>
bool Satisfies(const Rule& rule, const T& value) {
  if constexpr (IsList<T>::value) {
    return value.size() >= rule.min_size &&
           std::all_of(value.begin(), value.end(), [&](const auto& x) { return Satisfies(rule, x); });
  } else if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) {
    return !rule.number || rule.number(static_cast<double>(value));
  } else if constexpr (std::is_same_v<T, std::string>) {
    return rule.one_of.empty() || std::find(rule.one_of.begin(), rule.one_of.end(), value) != rule.one_of.end();
  } else {
    return true;
  }
}

/// How a caller spells a field in its errors (a config key with its prefix, a CLI flag).
using NameOf = std::function<std::string(const char*)>;
/// The field's own name.
inline std::string AsNamed(const char* name) { return name; }

/// Visits every field and throws InputError "`where`: 'NAME' must RULE, got VALUE" for the
/// first one that breaks its rule; `name_of` spells a field as the caller's user wrote it
/// (a config key with its prefix, a CLI flag).
template <class Options>
void Validate(const Options& options, const std::string& where, const NameOf& name_of = AsNamed) {
  Options copy = options;
  auto check = [&](const char* name, const auto& value, const char*, const Rule& rule = {}) {
    if (!Satisfies(rule, value)) ThrowInput("{}: '{}' must {}, got {}", where, name_of(name), rule.what, value);
  };
  VisitFields(check, copy);
}

}  // namespace advshield::schema
