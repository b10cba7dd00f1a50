// advshield envs [--json]: the benchmark environments and their specs.
#include <fmt/format.h>

#include <fmt/ranges.h>

#include <iostream>
#include <map>

#include "advshield/envs/registry.h"
#include "cli_util.h"
#include "command.h"

namespace advshield::cli {
namespace {

nlohmann::json EnvJson(const std::string& summary, const std::map<std::string, std::string>& options, const Env& env) {
  const EnvSpec& s = env.Spec();
  nlohmann::json j;
  j["name"] = s.name;
  j["summary"] = summary;
  j["description"] = s.description;
  j["obs_dim"] = s.ObsDim();
  j["state_dim"] = s.StateDim();
  j["action_dim"] = s.ActionDim();
  j["attack_dim"] = s.AttackDim();
  j["horizon"] = s.horizon;
  j["dt"] = s.dt;
  j["reconstructed"] = s.reconstructed;
  j["default_spec"] = s.default_spec;
  j["specs"] = s.specs;
  j["variables"] = s.variables;
  j["attack_dims"] = s.attack_dims;
  j["default_filter"] = s.default_filter;
  j["builtin_policies"] = env.BuiltinPolicies();
  j["options"] = options;
  j["notes"] = s.notes;
  return j;
}

// The text form; `detail` adds the variables, attack dims and default filter.
void PrintEnv(const std::map<std::string, std::string>& options, const Env& env, bool detail) {
  const EnvSpec& s = env.Spec();
  fmt::print("{}{}\n  {}\n  obs/state/action dims {}/{}/{}, horizon {}, dt {} s\n", s.name,
             s.reconstructed ? "  [reconstructed]" : "", s.description, s.ObsDim(), s.StateDim(), s.ActionDim(),
             s.horizon, s.dt);
  std::string builtins;
  for (const auto& b : env.BuiltinPolicies()) builtins += " " + b;
  fmt::print("  policies: zero random{}\n", builtins);
  const std::string& spec = s.default_spec;
  fmt::print("  default spec: {}\n", spec.size() > 160 && !detail ? spec.substr(0, 157) + "..." : spec);
  for (const auto& [name, text] : s.specs) fmt::print("  spec '{}': {}\n", name, text);
  for (const auto& [key, help] : options) fmt::print("  option {}: {}\n", key, help);
  if (detail) {
    fmt::print("  variables: {}\n", fmt::join(s.variables, " "));
    fmt::print("  attack dims: {}\n", fmt::join(s.attack_dims, " "));
    fmt::print("  default filter: {}\n", fmt::join(s.default_filter, " "));
  }
  if (!s.notes.empty()) fmt::print("  notes: {}\n", s.notes);
  fmt::print("\n");
}

RegisterCommand reg("envs", "List the benchmark environments with dimensions, horizon and default spec",
                    [](CLI::App& app) -> std::function<int()> {
                      auto json = std::make_shared<bool>(false);
                      auto one = std::make_shared<std::string>();
                      app.add_flag("--json", *json, "Write a JSON array to stdout");
                      app.add_option("--env", *one,
                                     "Describe one env in full (variables, attack dims), a registered name or a "
                                     "system file (*.yaml)");
                      return [json, one] {
                        nlohmann::json all = nlohmann::json::array();
                        if (!one->empty()) {
                          const auto env = MakeEnv(*one);
                          if (*json) {
                            all.push_back(EnvJson(env->Spec().description, {}, *env));
                          } else {
                            PrintEnv({}, *env, true);
                          }
                        }
                        for (const auto& entry : one->empty() ? EnvRegistry() : std::vector<EnvEntry>{}) {
                          const auto env = entry.make({});
                          if (*json) {
                            all.push_back(EnvJson(entry.summary, entry.option_help, *env));
                          } else {
                            PrintEnv(entry.option_help, *env, false);
                          }
                        }
                        if (*json) std::cout << all.dump(2) << "\n";
                        return 0;
                      };
                    });

}  // namespace
}  // namespace advshield::cli
