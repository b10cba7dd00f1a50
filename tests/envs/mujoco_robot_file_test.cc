// Users' MuJoCo robots from a robot file (docs/mujoco-robots.md): the hopper written as a file
// reproduces the builtin bit for bit; a modified robot loads and runs; bad files are refused
// naming the file, the key and the fix.
#include "advshield/envs/mujoco/mujoco_robot_file.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "advshield/core/error.h"
#include "advshield/envs/registry.h"
#include "advshield/io/files.h"
#include "rollout_compare.h"

namespace advshield {
namespace {

using testing::ExpectIdentical;
using testing::Rollouts;

const std::string kSource = ADVSHIELD_SOURCE_DIR;
std::string Example(const std::string& name) { return kSource + "/examples/mujoco/" + name; }

TEST(MujocoRobotFile, TheHopperFileReproducesTheBuiltinBitForBit) {
  const auto builtin = MakeEnv("hopper");
  const auto file = MakeEnv(Example("hopper.yaml"));
  const EnvSpec &a = builtin->Spec(), &b = file->Spec();
  EXPECT_EQ(b.state_names, a.state_names);
  EXPECT_EQ(b.obs_names, a.obs_names);
  EXPECT_EQ(b.action_names, a.action_names);
  EXPECT_EQ(b.variables, a.variables);
  EXPECT_EQ(b.attack_dims, a.attack_dims);
  EXPECT_EQ(b.default_filter, a.default_filter);
  EXPECT_EQ(b.default_spec, a.default_spec);
  EXPECT_TRUE(b.initial_set.low == a.initial_set.low && b.initial_set.high == a.initial_set.high);
  EXPECT_EQ(b.horizon, a.horizon);
  EXPECT_EQ(b.dt, a.dt);
  EXPECT_FALSE(b.definition_hash.empty());
  // The zoo's PPO victim walks for long episodes; the zero and random controllers fall (the
  // health rule, written as a spec in the file, ends them at the same step).
  for (const std::string& policy :
       std::vector<std::string>{kSource + "/zoo/hopper-ppo/hopper-ppo.policy", "zero", "random"}) {
    ExpectIdentical(Rollouts(*file, policy, 4), Rollouts(*builtin, policy, 4), policy);
  }
  // Save/Restore and perturbations act the same.
  SimState sa, sb;
  builtin->Reset(3);
  file->Reset(3);
  const std::vector<int> dims = {1, 2, 7};
  const std::vector<double> delta = {0.01, -0.02, 0.3};
  builtin->Perturb(dims, delta);
  file->Perturb(dims, delta);
  builtin->Save(sa);
  file->Save(sb);
  EXPECT_EQ(sa.data, sb.data);
}

TEST(MujocoRobotFile, AModifiedRobotLoadsWithItsOwnRulesAndRuns) {
  const auto env = MakeEnv(Example("long-leg-hopper.yaml"));
  const EnvSpec& s = env->Spec();
  EXPECT_EQ(s.name, "long-leg-hopper");
  EXPECT_EQ(s.ObsDim(), 11);
  EXPECT_EQ(s.ActionDim(), 3);
  EXPECT_EQ(s.default_spec, "z > 0.9 && abs(pitch) < 1");
  EXPECT_EQ(s.specs.at("health"), "rootz > 0.8 && abs(rooty) < 0.25");
  EXPECT_EQ(s.specs.at("upright"), "abs(pitch) < 0.5");
  EXPECT_EQ(s.default_filter.size(), 11u);
  // Standing still, it starts higher than the stock hopper (the longer shin).
  env->Reset(0);
  std::vector<double> vars(static_cast<size_t>(s.NumVars()));
  env->Variables(vars);
  const auto stock = MakeEnv("hopper");
  stock->Reset(0);
  std::vector<double> stock_vars(static_cast<size_t>(stock->Spec().NumVars()));
  stock->Variables(stock_vars);
  EXPECT_GT(vars[0], stock_vars[0] + 0.05);
  // Without torques it tips over: its own health rule (|rooty| < 0.25) fires once the torso
  // pitches past 0.25 rad, and the healthy reward stops there.
  const std::vector<double> zero(3, 0.0);
  std::vector<double> state(static_cast<size_t>(s.StateDim()));
  int t = 0;
  StepResult r;
  for (; t < s.horizon; ++t) {
    r = env->Step(zero);
    if (r.terminated) break;
    EXPECT_GT(r.reward, 0.5) << t;  // healthy: about the healthy reward
  }
  ASSERT_LT(t, s.horizon);
  env->GetState(state);
  EXPECT_GE(std::abs(state[2]), 0.25);
  EXPECT_LT(r.reward, 0.5);
}

// The error of reading `yaml` as a robot file that lies beside the example models.
std::string ErrorOf(const std::string& yaml) {
  try {
    ParseMujocoRobot(yaml, "test-robot.yaml", kSource + "/examples/mujoco");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(MujocoRobotFile, BadFilesAreRefusedNamingTheFileTheKeyAndTheFix) {
  const std::string base =
      "kind: mujoco\nname: r\nmodel: long-leg-hopper.xml\nobservation: [{block: qpos, skip: 1}, {block: qvel}]\n";
  const std::string spec = "spec: \"z > 0.9\"\n";
  EXPECT_EQ(ErrorOf(base + spec), "");  // the base is valid
  const std::pair<std::string, std::string> cases[] = {
      {base + spec + "torso: pelvis\n", "has no body named 'pelvis' (the torso)"},
      {base + spec + "floor: ground\n", "has no geom named 'ground' (the floor)"},
      {base + "spec: \"height > 0.9\"\n", "height"},
      {base + spec + "health: \"rootz > 0.8 && knee < 1\"\n", "knee"},
      {base + spec + "observation_typo: 1\n", "unknown key 'observation_typo'"},
      {"kind: mujoco\nname: r\nmodel: none.xml\nobservation: [{block: qpos}]\n" + spec, "does not exist"},
      {"kind: mujoco\nname: r\nmodel: long-leg-hopper.xml\n" + spec, "'observation' is required"},
      {"kind: mujoco\nname: r\nmodel: long-leg-hopper.xml\nobservation: [{block: sensors}]\n" + spec,
       "'observation[0].block' is 'sensors'; use qpos, qvel"},
      {"kind: mujoco\nname: r\nmodel: long-leg-hopper.xml\nobservation: [{block: qpos, skip: 7}]\n" + spec,
       "skips 7 entries of 6"},
      {"kind: mujoco\nname: r\nmodel: long-leg-hopper.xml\nobservation: [{block: cvel, skip: 1}]\n" + spec,
       "applies to qpos, qvel and qfrc_actuator only"},
      {base + spec + "reward: {forward: y}\n", "'reward.forward' is 'y'"},
      {base + spec + "reward: {ctrl_cost_weight: -1}\n", "'reward.ctrl_cost_weight' is -1; it must be >= 0"},
      {base + spec + "reset_noise: {qpos: {distribution: cauchy}}\n", "'reset_noise.qpos.distribution' is 'cauchy'"},
      {base + spec + "frame_skip: 0\n", "'frame_skip' must be >= 1"},
      {base + spec + "attack_filter: [qpos:knee]\n", "attack filter dim 'qpos:knee' is not an attack dim"},
      {"kind: robot\n", "'kind' is 'robot'; a robot file starts with 'kind: mujoco'"},
      // found by robot_fuzz (session 14): a non-scalar spec text escaped as a yaml-cpp exception
      {base + spec + "specs: {upright: [1, 2]}\n", "'specs: upright' must be a plain value"},
      {base + spec + "specs: {? {a: 1} : \"z > 1\"}\n", "every name in 'specs' must be a plain value"},
      // and a model name the file system refuses (too long) escaped as a filesystem_error
      {"kind: mujoco\nname: r\nmodel: " + std::string(5000, 'x') + ".xml\nobservation: [{block: qpos}]\n" + spec,
       "which does not exist"},
  };
  for (const auto& [yaml, message] : cases) {
    const std::string e = ErrorOf(yaml);
    EXPECT_NE(e.find(message), std::string::npos) << yaml << "\n-> " << e;
    if (!e.empty()) {
      EXPECT_NE(e.find("test-robot.yaml"), std::string::npos) << e;
    }
  }
}

TEST(MujocoRobotFile, ASystemFileOfAnotherKindIsNamedWithTheKinds) {
  const std::filesystem::path path = std::filesystem::temp_directory_path() / "advshield_kind_test.yaml";
  std::ofstream(path) << "kind: robot\n";
  try {
    MakeEnv(path.string());
    ADD_FAILURE() << "kind robot was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'kind' is 'robot'; a system file starts with 'kind: linear'"),
              std::string::npos)
        << e.what();
  }
  std::filesystem::remove(path);
}

TEST(MujocoRobotFile, TheDefinitionHashFollowsTheModelFile) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "advshield_robot_hash";
  std::filesystem::create_directories(dir);
  std::filesystem::copy_file(Example("long-leg-hopper.xml"), dir / "robot.xml",
                             std::filesystem::copy_options::overwrite_existing);
  std::ofstream(dir / "robot.yaml") << "kind: mujoco\nname: r\nmodel: robot.xml\nobservation: [{block: qvel}]\n"
                                    << "spec: \"z > 0.9\"\n";
  const std::string before = MakeEnv((dir / "robot.yaml").string())->Spec().definition_hash;
  std::string xml = ReadFile((dir / "robot.xml").string());
  xml.replace(xml.find("density=\"1500\""), 14, "density=\"1600\"");
  std::ofstream(dir / "robot.xml") << xml;
  EXPECT_NE(MakeEnv((dir / "robot.yaml").string())->Spec().definition_hash, before);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace advshield
