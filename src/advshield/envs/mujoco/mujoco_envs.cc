// Registration of the MuJoCo locomotion envs (models under data/mujoco/, found by FindDataFile).
#include <map>
#include <string>

#include "advshield/core/error.h"
#include "advshield/envs/mujoco/data_path.h"
#include "advshield/envs/mujoco/mujoco_env.h"
#include "advshield/envs/registry.h"
#include "advshield/spec/spec.h"

namespace advshield {

namespace {

const std::map<std::string, std::string> kOptions = {
    {"health",
     "gymnasium (default: Gymnasium v5's termination rule and healthy reward) | paper (also unhealthy, so "
     "terminated and without the healthy reward, where the default (paper) safety spec fails: for training "
     "controllers that keep that spec)"},
    {"fall_penalty",
     "with health=paper: reward subtracted on the step where the paper's spec fails and the episode ends "
     "(default 0, a number >= 0), so a learner pays for a fall beyond the reward it forgoes"},
};

std::unique_ptr<Env> MakeRobot(MujocoRobot robot, const char* file, const std::string& name,
                               const EnvOptions& options) {
  OptionReader reader(name, options);
  const std::string health = reader.Choice("health", "gymnasium", {"gymnasium", "paper"});
  const double fall_penalty = reader.Number("fall_penalty", 0.0, 0.0);
  reader.Finish();
  if (fall_penalty > 0.0 && health != "paper")
    ThrowInput(
        "env '{}': option fall_penalty={} needs health=paper (only the paper's rule ends an episode with a "
        "fall); add health=paper",
        name, options.at("fall_penalty"));
  std::shared_ptr<const MujocoSetup> setup;
  std::shared_ptr<const EnvSpec> spec;
  BuildMujocoSetup(BuiltinRobotRules(robot), FindDataFile(std::string("mujoco/") + file), setup, spec);
  auto with_options = std::make_shared<EnvSpec>(*spec);
  with_options->options = {{"health", health}};
  if (fall_penalty > 0.0) with_options->options["fall_penalty"] = options.at("fall_penalty");
  if (health == "paper") {
    auto s = std::make_shared<MujocoSetup>(*setup);
    s->health_spec = std::make_shared<const Spec>(Spec::Parse(spec->default_spec, spec->variables));
    s->terminates = true;
    s->fall_penalty = fall_penalty;
    setup = std::move(s);
  }
  return std::make_unique<MujocoEnv>(std::move(with_options), std::move(setup));
}

}  // namespace

void RegisterMujocoEnvs(std::vector<EnvEntry>& r) {
  r.push_back({"hopper", "MuJoCo Hopper, Gymnasium v5 rules (12 states, 11 obs, 3 torques)", kOptions,
               [](const EnvOptions& o) { return MakeRobot(MujocoRobot::kHopper, "hopper.xml", "hopper", o); }});
  r.push_back({"half-cheetah", "MuJoCo HalfCheetah, Gymnasium v5 rules (18 states, 17 obs, 6 torques)", kOptions,
               [](const EnvOptions& o) {
                 return MakeRobot(MujocoRobot::kHalfCheetah, "half_cheetah.xml", "half-cheetah", o);
               }});
  r.push_back({"ant", "MuJoCo Ant, Gymnasium v5 rules (29 states, 105 obs, 8 torques)", kOptions,
               [](const EnvOptions& o) { return MakeRobot(MujocoRobot::kAnt, "ant.xml", "ant", o); }});
  r.push_back({"humanoid", "MuJoCo Humanoid, Gymnasium v5 rules (47 states, 348 obs, 17 torques)", kOptions,
               [](const EnvOptions& o) { return MakeRobot(MujocoRobot::kHumanoid, "humanoid.xml", "humanoid", o); }});
}

}  // namespace advshield
