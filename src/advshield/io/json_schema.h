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

}  // namespace advshield::schema
