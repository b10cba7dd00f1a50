// Name -> constructor registry of environments.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "advshield/envs/env.h"

namespace advshield {

/// Construction options, "key=value" pairs from the CLI (--env-opt) or a config.
using EnvOptions = std::map<std::string, std::string>;

/// One registered environment.
struct EnvEntry {
  std::string name;
  std::string summary;  ///< One line for listings.
  /// Accepted option keys with a one-line description each (unknown keys are rejected).
  std::map<std::string, std::string> option_help;
  std::function<std::unique_ptr<Env>(const EnvOptions&)> make;
};

/// All registered environments, in registration order.
const std::vector<EnvEntry>& EnvRegistry();
/// Builds env `name`, a registered env or a system file (*.yaml, docs/linear-systems.md);
/// throws InputError for an unknown name or option (listing accepted ones).
std::unique_ptr<Env> MakeEnv(const std::string& name, const EnvOptions& options = {});
/// Parses "k=v,k2=v2" into options; throws InputError on a malformed item.
EnvOptions ParseEnvOptions(const std::string& text);

/// Reads options with checking: every key must be consumed, values must parse.
class OptionReader {
 public:
  OptionReader(std::string env_name, const EnvOptions& options);
  /// The value of `key`, or `fallback`; `allowed` (if non-empty) lists the accepted values.
  std::string Choice(const std::string& key, const std::string& fallback, const std::vector<std::string>& allowed);
  /// The value of `key` as a finite number >= `min`, or `fallback`.
  double Number(const std::string& key, double fallback, double min);
  /// Throws InputError if any key was never read.
  void Finish() const;

 private:
  std::string env_;
  EnvOptions options_;
  std::vector<std::string> read_;
};

// Registration functions of each env family (called once by EnvRegistry()).
void RegisterClassicEnvs(std::vector<EnvEntry>& registry);
void RegisterF16Envs(std::vector<EnvEntry>& registry);
void RegisterMujocoEnvs(std::vector<EnvEntry>& registry);

}  // namespace advshield
