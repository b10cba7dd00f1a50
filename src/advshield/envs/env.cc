#include "advshield/envs/env.h"

#include "advshield/core/error.h"

namespace advshield {

std::string EnvSpec::SpecText(const std::string& name_or_text) const {
  if (name_or_text.empty() || name_or_text == "default") return default_spec;
  auto it = specs.find(name_or_text);
  return it == specs.end() ? name_or_text : it->second;
}

std::optional<LinearFeedbackLaw> Env::BuiltinPolicy(const std::string& /*name*/) const { return std::nullopt; }

std::vector<int> ResolveAttackDims(const EnvSpec& spec, const Names& names) {
  if (names.empty()) {
    ThrowInput("attack filter for env '{}' is empty; name at least one of its attack dims", spec.name);
  }
  std::vector<int> out;
  for (const auto& n : names) {
    const int i = IndexOf(spec.attack_dims, n);
    if (i < 0) {
      std::string known;
      for (size_t k = 0; k < spec.attack_dims.size(); ++k) known += (k ? ", " : "") + spec.attack_dims[k];
      ThrowInput("unknown attack dim '{}' for env '{}'; accepted: {}", n, spec.name, known);
    }
    for (int j : out) {
      if (j == i) ThrowInput("attack dim '{}' is listed twice in the filter for env '{}'", n, spec.name);
    }
    out.push_back(i);
  }
  return out;
}

}  // namespace advshield
