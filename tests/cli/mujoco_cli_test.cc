#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "cli_test_util.h"

namespace advshield {
namespace {

using testing::RunCli;

TEST(MujocoCli, EnvsListsTheFourRobotsWithDims) {
  const auto r = RunCli("envs --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  std::map<std::string, std::array<int, 4>> dims;
  for (const auto& e : j) dims[e["name"]] = {e["obs_dim"], e["state_dim"], e["action_dim"], e["attack_dim"]};
  EXPECT_EQ(dims["hopper"], (std::array<int, 4>{11, 12, 3, 12}));
  EXPECT_EQ(dims["half-cheetah"], (std::array<int, 4>{17, 18, 6, 18}));
  EXPECT_EQ(dims["ant"], (std::array<int, 4>{105, 29, 8, 28}));
  EXPECT_EQ(dims["humanoid"], (std::array<int, 4>{348, 47, 17, 46}));
  const auto text = RunCli("envs");
  EXPECT_NE(text.out.find("hopper\n"), std::string::npos);
  EXPECT_NE(text.out.find("default spec: z > 0.8 && abs(pitch) < 1"), std::string::npos);
}

TEST(MujocoCli, RandomRolloutsRunOnEveryRobot) {
  const auto r = RunCli("rollout --env hopper --policy random --episodes 2 --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("env hopper"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("safe: "), std::string::npos) << r.out;
  for (const char* env : {"half-cheetah", "ant", "humanoid"}) {
    const auto j =
        RunCli(std::string("rollout --env ") + env + " --policy random --episodes 2 --steps 20 --json --quiet");
    ASSERT_EQ(j.exit_code, 0) << env << ": " << j.err;
    const auto out = nlohmann::json::parse(j.out);
    EXPECT_EQ(out["episodes"].size(), 2u) << env;
    EXPECT_EQ(out["episodes"][0]["steps"], 20) << env;
  }
  // The Gymnasium health rule as a named spec; a bad option is an input error (exit 2).
  EXPECT_EQ(RunCli("rollout --env hopper --policy zero --spec health --steps 10 --quiet").exit_code, 0);
  const auto bad = RunCli("rollout --env hopper --env-opt frame_skip=2 --policy zero --quiet");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("frame_skip"), std::string::npos) << bad.err;
}

TEST(MujocoCli, ARobotFileIsAnEnvForEveryCommand) {
  const std::string file = std::string(ADVSHIELD_SOURCE_DIR) + "/examples/mujoco/long-leg-hopper.yaml";
  const auto d = RunCli("envs --env " + file + " --json");
  ASSERT_EQ(d.exit_code, 0) << d.err;
  const auto j = nlohmann::json::parse(d.out);
  ASSERT_EQ(j.size(), 1u);
  EXPECT_EQ(j[0]["name"], "long-leg-hopper");
  EXPECT_EQ(j[0]["attack_dim"], 12);
  const std::string dir = ::testing::TempDir() + "/robot_file_attack";
  std::filesystem::remove_all(dir);
  // (The random controller falls within the horizon, so the attack's spec here only bounds speed.)
  const auto a =
      RunCli("attack --env " + file + " --spec 'abs(v_rootx) < 50' --policy random --method random --eps 0.05 " +
             "--samples 64 --seed 2 --threads 2 --out " + dir);
  ASSERT_EQ(a.exit_code, 0) << a.err;
  const auto m = nlohmann::json::parse(std::ifstream(dir + "/metrics.json"));
  EXPECT_EQ(m["attack_random"]["env"], "long-leg-hopper");
  EXPECT_EQ(m["attack_random"]["evaluations"], 64);
  const auto bad = RunCli("rollout --env " + file + " --env-opt health=paper --policy zero --quiet");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("write the setting into the file"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace advshield
