// libFuzzer target: users' MuJoCo robot files (docs/mujoco-robots.md). An input is YAML text
// read as a robot file in examples/mujoco/ (so that its model paths resolve there); when
// ParseMujocoRobot accepts it, the env is reset, stepped with zero and extreme actions,
// perturbed on every attack dim, saved and restored, and its spec is evaluated. Every step
// must return or throw InputError: any other exception, a crash or a sanitizer report is a
// bug. The seed corpus is examples/mujoco/*.yaml.
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "advshield/core/error.h"
#include "advshield/envs/mujoco/mujoco_robot_file.h"
#include "advshield/spec/spec.h"

using namespace advshield;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > 8192) return 0;  // a robot file is a page; longer inputs only slow the search
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto env = ParseMujocoRobot(text, "fuzz.yaml", std::string(ADVSHIELD_SOURCE_DIR) + "/examples/mujoco");
    const EnvSpec& es = env->Spec();
    if (es.horizon > 100000) return 0;
    env->Reset(1);
    std::vector<double> obs(static_cast<size_t>(es.ObsDim())), action(static_cast<size_t>(es.ActionDim()), 0.0);
    std::vector<double> vars(static_cast<size_t>(es.NumVars()));
    for (int t = 0; t < 3; ++t) env->Step(action);
    for (double& a : action) a = std::numeric_limits<double>::max();
    env->Step(action);
    env->Observe(obs);
    env->Variables(vars);
    const Spec spec = Spec::Parse(es.default_spec, es.variables);
    (void)spec.Robustness(vars);
    std::vector<int> dims(static_cast<size_t>(es.AttackDim()));
    std::vector<double> delta(dims.size(), 0.05);
    for (size_t i = 0; i < dims.size(); ++i) dims[i] = static_cast<int>(i);
    env->Reset(2);
    env->Perturb(dims, delta);
    SimState s;
    env->Save(s);
    env->Step(action);
    env->Restore(s);
  } catch (const InputError&) {
  }
  return 0;
}
