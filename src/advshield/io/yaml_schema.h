// Schema visitors for YAML (core/schema.h): strict loading of a config section and its
// effective-config form.
#pragma once

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include "advshield/core/error.h"
#include "advshield/core/schema.h"
#include "advshield/io/yaml_map.h"

namespace advshield::schema {

/// Reads `options` from the keys `prefix` + name of `map` (absent keys keep the struct's
/// defaults) and checks each rule: InputError naming the mapping, the key and the rule.
template <class Options>
void ReadYaml(StrictMap& map, Options& options, const std::string& prefix = "") {
  auto read = [&](const char* name, auto& value, const char*, const Rule& rule = {}) {
    using T = std::remove_reference_t<decltype(value)>;
    const std::string key = prefix + name;
    if constexpr (std::is_same_v<T, std::vector<std::string>>) {
      value = map.Strings(key, value);
    } else if constexpr (std::is_same_v<T, std::vector<double>>) {
      value = map.Doubles(key, value);
    } else if constexpr (IsList<T>::value) {
      using E = typename T::value_type;
      const std::vector<double> xs = map.Doubles(key, std::vector<double>(value.begin(), value.end()));
      value.clear();
      for (double x : xs) {
        if (x != std::floor(x) || std::abs(x) > 1e15)
          ThrowInput("{}: '{}' must hold integers, got {}", map.Where(), key, x);
        // In E's range: a larger number would not convert (undefined behaviour, found by config_fuzz).
        if (x < static_cast<double>(std::numeric_limits<E>::min()) ||
            x > static_cast<double>(std::numeric_limits<E>::max()))
          ThrowInput("{}: '{}' must hold integers between {} and {}, got {}", map.Where(), key,
                     std::numeric_limits<E>::min(), std::numeric_limits<E>::max(), x);
        value.push_back(static_cast<E>(x));
      }
    } else if constexpr (std::is_same_v<T, bool>) {
      value = map.Bool(key, value);
    } else if constexpr (std::is_integral_v<T>) {
      const int64_t x = map.Int(key, static_cast<int64_t>(value));
      if (x < static_cast<int64_t>(std::numeric_limits<T>::min()) ||
          (x > 0 && static_cast<uint64_t>(x) > static_cast<uint64_t>(std::numeric_limits<T>::max())))  // not wrapped
        ThrowInput("{}: '{}' must be an integer between {} and {}, got {}", map.Where(), key,
                   std::numeric_limits<T>::min(), std::numeric_limits<T>::max(), x);
      value = static_cast<T>(x);
    } else if constexpr (std::is_floating_point_v<T>) {
      value = map.Double(key, value);
    } else {
      value = map.String(key, value);
    }
    if (!Satisfies(rule, value)) ThrowInput("{}: '{}' must {}, got {}", map.Where(), key, rule.what, value);
  };
  VisitFields(read, options);
}

/// Emits every field of `options` as `prefix` + name: value pairs into an open mapping.
template <class Options>
void WriteYaml(YAML::Emitter& out, const Options& options, const std::string& prefix = "") {
  Options copy = options;
  auto write = [&](const char* name, const auto& value, const char*, const Rule& = {}) {
    using T = std::remove_cvref_t<decltype(value)>;
    out << YAML::Key << prefix + name << YAML::Value;
    if constexpr (IsList<T>::value) out << YAML::Flow;
    out << value;
  };
  VisitFields(write, copy);
}

}  // namespace advshield::schema
