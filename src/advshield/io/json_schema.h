// Schema visitor for JSON (core/schema.h): the settings of stage keys and settings records.
#pragma once

#include <nlohmann/json.hpp>

#include "advshield/core/schema.h"

namespace advshield::schema {

/// Every field of `options` as a JSON object keyed by name.
template <class Options>
nlohmann::json ToJson(const Options& options) {
  Options copy = options;
  nlohmann::json j = nlohmann::json::object();
  auto write = [&](const char* name, const auto& value, const char*, const Rule& = {}) { j[name] = value; };
  VisitFields(write, copy);
  return j;
}

/// The fields of `options` that a stage key holds: every field but those at their
/// Rule::unkeyed_at value.
template <class Options>
nlohmann::json ToKeyJson(const Options& options) {
  Options copy = options;
  nlohmann::json j = nlohmann::json::object();
  auto write = [&](const char* name, const auto& value, const char*, const Rule& rule = {}) {
    if (rule.unkeyed_at && fmt::format("{}", value) == *rule.unkeyed_at) return;
    j[name] = value;
  };
  VisitFields(write, copy);
  return j;
}

}  // namespace advshield::schema
