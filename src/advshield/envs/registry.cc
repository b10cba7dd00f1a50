#include "advshield/envs/registry.h"

#include "advshield/core/error.h"
#include "advshield/core/parse.h"
#include "advshield/envs/system_file.h"

namespace advshield {

const std::vector<EnvEntry>& EnvRegistry() {
  static const std::vector<EnvEntry> registry = [] {
    std::vector<EnvEntry> r;
    RegisterClassicEnvs(r);
    RegisterF16Envs(r);
    RegisterMujocoEnvs(r);
    return r;
  }();
  return registry;
}

std::unique_ptr<Env> MakeEnv(const std::string& name, const EnvOptions& options) {
  if (IsSystemFile(name)) {
    if (!options.empty()) {
      ThrowInput("env options ({}=...) do not apply to the system file '{}'; write the setting into the file",
                 options.begin()->first, name);
    }
    return LoadSystemFile(name);
  }
  for (const auto& e : EnvRegistry()) {
    if (e.name != name) continue;
    for (const auto& [k, v] : options) {
      if (!e.option_help.count(k)) {
        std::string keys;
        for (const auto& [ok, help] : e.option_help) keys += (keys.empty() ? "" : ", ") + ok;
        ThrowInput("unknown option '{}' for env '{}'; accepted: {}", k, name, keys.empty() ? "(none)" : keys);
      }
    }
    return e.make(options);
  }
  std::string names;
  for (const auto& e : EnvRegistry()) names += (names.empty() ? "" : ", ") + e.name;
  ThrowInput(
      "unknown env '{}'; available: {}, or a system file (*.yaml: docs/linear-systems.md, docs/mujoco-robots.md)", name,
      names);
}

EnvOptions ParseEnvOptions(const std::string& text) {
  EnvOptions out;
  if (Trim(text).empty()) return out;
  for (const auto& item : Split(text, ',')) {
    const size_t eq = item.find('=');
    if (eq == std::string::npos || eq == 0) {
      ThrowInput("env option '{}' is not of the form key=value (e.g. variant=vrl)", item);
    }
    out[Trim(item.substr(0, eq))] = Trim(item.substr(eq + 1));
  }
  return out;
}

OptionReader::OptionReader(std::string env_name, const EnvOptions& options)
    : env_(std::move(env_name)), options_(options) {}

std::string OptionReader::Choice(const std::string& key, const std::string& fallback,
                                 const std::vector<std::string>& allowed) {
  read_.push_back(key);
  auto it = options_.find(key);
  if (it == options_.end()) return fallback;
  if (!allowed.empty()) {
    bool ok = false;
    std::string list;
    for (const auto& a : allowed) {
      ok = ok || a == it->second;
      list += (list.empty() ? "" : ", ") + a;
    }
    if (!ok) ThrowInput("env '{}': option {}={} is not accepted; use one of: {}", env_, key, it->second, list);
  }
  return it->second;
}

double OptionReader::Number(const std::string& key, double fallback, double min) {
  read_.push_back(key);
  auto it = options_.find(key);
  if (it == options_.end()) return fallback;
  const double value = ParseFinite(it->second, fmt::format("env '{}': option {}", env_, key));
  if (value < min)
    ThrowInput("env '{}': option {}={} is below {}; give a number >= {}", env_, key, it->second, min, min);
  return value;
}

void OptionReader::Finish() const {
  for (const auto& [k, v] : options_) {
    bool seen = false;
    for (const auto& r : read_) seen = seen || r == k;
    if (!seen) ThrowInput("env '{}': unknown option '{}'", env_, k);
  }
}

}  // namespace advshield
