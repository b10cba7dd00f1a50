// advshield envs [--json]: the benchmark environments and their specs.
#include <fmt/format.h>

#include <iostream>

#include "advshield/envs/registry.h"
#include "cli_util.h"
#include "command.h"

namespace advshield::cli {
namespace {

nlohmann::json EnvJson(const EnvEntry& entry, const Env& env) {
  const EnvSpec& s = env.Spec();
  nlohmann::json j;
  j["name"] = s.name;
  j["summary"] = entry.summary;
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
  j["default_filter"] = s.default_filter;
  j["builtin_policies"] = env.BuiltinPolicies();
  j["options"] = entry.option_help;
  j["notes"] = s.notes;
  return j;
}

RegisterCommand reg("envs", "List the benchmark environments with dimensions, horizon and default spec",
                    [](CLI::App& app) -> std::function<int()> {
                      auto json = std::make_shared<bool>(false);
                      app.add_flag("--json", *json, "Write a JSON array to stdout");
                      return [json] {
                        nlohmann::json all = nlohmann::json::array();
                        for (const auto& entry : EnvRegistry()) {
                          const auto env = entry.make({});
                          if (*json) {
                            all.push_back(EnvJson(entry, *env));
                            continue;
                          }
                          const EnvSpec& s = env->Spec();
                          fmt::print("{}{}\n  {}\n  obs/state/action dims {}/{}/{}, horizon {}, dt {} s\n", s.name,
                                     s.reconstructed ? "  [reconstructed]" : "", s.description, s.ObsDim(),
                                     s.StateDim(), s.ActionDim(), s.horizon, s.dt);
                          std::string builtins;
                          for (const auto& b : env->BuiltinPolicies()) builtins += " " + b;
                          fmt::print("  policies: zero random{}\n", builtins);
                          const std::string& spec = s.default_spec;
                          fmt::print("  default spec: {}\n", spec.size() > 160 ? spec.substr(0, 157) + "..." : spec);
                          for (const auto& [name, text] : s.specs) fmt::print("  spec '{}': {}\n", name, text);
                          for (const auto& [key, help] : entry.option_help) fmt::print("  option {}: {}\n", key, help);
                          if (!s.notes.empty()) fmt::print("  notes: {}\n", s.notes);
                          fmt::print("\n");
                        }
                        if (*json) std::cout << all.dump(2) << "\n";
                        return 0;
                      };
                    });

}  // namespace
}  // namespace advshield::cli
