// An env with a policy and its default (paper) spec, built by registry names: the starting
// point of the attack and ceiling tests.
#pragma once

#include <memory>
#include <string>

#include "advshield/envs/registry.h"
#include "advshield/policy/policy.h"
#include "advshield/spec/spec.h"

namespace advshield::testing {

struct EnvFixture {
  std::unique_ptr<Env> env;
  std::unique_ptr<Policy> policy;
  Spec spec;
};

inline EnvFixture MakeEnvFixture(const std::string& env_name, const std::string& policy_name) {
  auto env = MakeEnv(env_name);
  auto policy = ResolvePolicy(policy_name, *env);
  Spec spec = Spec::Parse(env->Spec().default_spec, env->Spec().variables);
  return {std::move(env), std::move(policy), std::move(spec)};
}

}  // namespace advshield::testing
