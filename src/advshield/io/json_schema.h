// Schema visitor for JSON (core/schema.h): the settings of stage keys and settings records.
#pragma once

#include <nlohmann/json.hpp>

#include "advshield/core/schema.h"

namespace advshield::schema {

namespace detail {
/// The fields of `options` as a JSON object keyed by name; with `for_key`, without those at
/// their Rule::unkeyed_at value.
template <class Options>
nlohmann::json FieldsJson(const Options& options, bool for_key) {
  Options copy = options;
  nlohmann::json j = nlohmann::json::object();
  auto write = [&](const char* name, const auto& value, const char*, const Rule& rule = {}) {
    if (for_key && rule.unkeyed_at && fmt::format("{}", value) == *rule.unkeyed_at) return;
    j[name] = value;
  };
  VisitFields(write, copy);
  return j;
}
}  // namespace detail

/// Every field of `options` as a JSON object keyed by name (settings records).
template <class Options>
nlohmann::json ToJson(const Options& options) {
  return detail::FieldsJson(options, false);
}

/// The fields of `options` that a stage key holds: every field but those at their
/// Rule::unkeyed_at value.
template <class Options>
nlohmann::json ToKeyJson(const Options& options) {
  return detail::FieldsJson(options, true);
}

}  // namespace advshield::schema
