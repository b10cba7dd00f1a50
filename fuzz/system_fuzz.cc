// libFuzzer target: users' linear system files (docs/linear-systems.md). An input is YAML text;
// when ParseLinearSystem accepts it, the env is reset and stepped with zero and extreme
// actions, its builtin LQR is built and acts, and the exact ceiling decides its first state
// over a short window. Every step must return or throw InputError: any other exception, a
// crash, a GLPK abort or a sanitizer report is a bug. The seed corpus is examples/linear/.
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "advshield/ceiling/linear_recovery.h"
#include "advshield/core/error.h"
#include "advshield/envs/classic/linear_env.h"
#include "advshield/envs/classic/linear_system_file.h"
#include "advshield/policy/policy.h"
#include "advshield/spec/spec.h"

using namespace advshield;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > 4096) return 0;  // a system file of a few states; longer inputs only slow the search
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto env = ParseLinearSystem(text, "fuzz.yaml");
    const EnvSpec& es = env->Spec();
    if (es.StateDim() > 32 || es.horizon > 100000) return 0;
    env->Reset(1);
    std::vector<double> obs(static_cast<size_t>(es.ObsDim())), action(static_cast<size_t>(es.ActionDim()), 0.0);
    for (int t = 0; t < 5; ++t) env->Step(action);
    for (double& a : action) a = std::numeric_limits<double>::max();
    env->Step(action);
    const Spec spec = Spec::Parse(es.default_spec, es.variables);
    env->Reset(2);
    for (const auto& name : env->BuiltinPolicies()) {
      const auto policy = MakeBuiltinPolicy(*env, name);
      ActContext ctx;
      env->Observe(obs);
      policy->Act(obs, action, ctx);
    }
    if (const auto preds = spec.AffineConjunction()) {
      const auto problem = LinearSafetyProblem::FromEnv(dynamic_cast<const LinearEnv&>(*env), spec);
      Vec x(es.StateDim());
      env->GetState(std::span<double>(x.data(), static_cast<size_t>(x.size())));
      (void)DecideLinearRecovery(problem, x, 4);
    }
  } catch (const InputError&) {
  }
  return 0;
}
