// Registration of the MuJoCo locomotion envs (models under data/mujoco/, found by FindDataFile).
#include "advshield/envs/mujoco/data_path.h"
#include "advshield/envs/mujoco/mujoco_env.h"
#include "advshield/envs/registry.h"

namespace advshield {

namespace {

std::unique_ptr<Env> MakeRobot(MujocoRobot robot, const char* file, const std::string& name, const EnvOptions& options) {
  OptionReader reader(name, options);
  reader.Finish();
  std::shared_ptr<const MujocoSetup> setup;
  std::shared_ptr<const EnvSpec> spec;
  BuildMujocoSetup(robot, FindDataFile(std::string("mujoco/") + file), setup, spec);
  return std::make_unique<MujocoEnv>(std::move(spec), std::move(setup));
}

}  // namespace

void RegisterMujocoEnvs(std::vector<EnvEntry>& r) {
  r.push_back({"hopper", "MuJoCo Hopper, Gymnasium v5 rules (12 states, 11 obs, 3 torques)", {},
               [](const EnvOptions& o) { return MakeRobot(MujocoRobot::kHopper, "hopper.xml", "hopper", o); }});
  r.push_back({"half-cheetah", "MuJoCo HalfCheetah, Gymnasium v5 rules (18 states, 17 obs, 6 torques)", {},
               [](const EnvOptions& o) {
                 return MakeRobot(MujocoRobot::kHalfCheetah, "half_cheetah.xml", "half-cheetah", o);
               }});
  r.push_back({"ant", "MuJoCo Ant, Gymnasium v5 rules (29 states, 105 obs, 8 torques)", {},
               [](const EnvOptions& o) { return MakeRobot(MujocoRobot::kAnt, "ant.xml", "ant", o); }});
  r.push_back({"humanoid", "MuJoCo Humanoid, Gymnasium v5 rules (47 states, 348 obs, 17 torques)", {},
               [](const EnvOptions& o) { return MakeRobot(MujocoRobot::kHumanoid, "humanoid.xml", "humanoid", o); }});
}

}  // namespace advshield
