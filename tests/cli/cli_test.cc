#include <gtest/gtest.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "cli_test_util.h"

namespace advshield {
namespace {

using testing::RunCli;

TEST(Cli, EnvsJsonListsTheClassicEnvsWithDims) {
  const auto r = RunCli("envs --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  std::map<std::string, std::array<int, 3>> dims;
  for (const auto& e : j) dims[e["name"]] = {e["obs_dim"], e["state_dim"], e["action_dim"]};
  EXPECT_EQ(dims["pendulum"], (std::array<int, 3>{2, 2, 1}));
  EXPECT_EQ(dims["car-platoon-4"], (std::array<int, 3>{7, 7, 4}));
  EXPECT_EQ(dims["car-platoon-8"], (std::array<int, 3>{15, 15, 8}));
  EXPECT_EQ(dims["helicopter"], (std::array<int, 3>{28, 28, 4}));
  const auto text = RunCli("envs");
  EXPECT_NE(text.out.find("helicopter  [reconstructed]"), std::string::npos);
}

TEST(Cli, SpecCheckPrintsRobustness) {
  const auto r = RunCli("spec check \"x0 < 0.5 && x1 > -0.5\" --env pendulum --values x0=0.25,x1=0 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_DOUBLE_EQ(j["robustness"].get<double>(), 0.25);
  EXPECT_TRUE(j["holds"].get<bool>());
  const auto named = RunCli("spec check default --env pendulum --values x0=0.6,x1=0");
  ASSERT_EQ(named.exit_code, 0) << named.err;
  EXPECT_NE(named.out.find("-0.1"), std::string::npos);
  EXPECT_NE(named.out.find("violated"), std::string::npos);
}

TEST(Cli, RolloutJsonIsIdenticalForOneAndTwoThreads) {
  const std::string base = "rollout --env car-platoon-4 --policy random --episodes 20 --seed 5 --json --threads ";
  const auto a = RunCli(base + "1");
  const auto b = RunCli(base + "2");
  ASSERT_EQ(a.exit_code, 0) << a.err;
  ASSERT_EQ(b.exit_code, 0) << b.err;
  EXPECT_EQ(a.out, b.out);
  const auto j = nlohmann::json::parse(a.out);
  EXPECT_EQ(j["episodes"].size(), 20u);
  EXPECT_EQ(j["episodes_total"], 20);
  for (const char* key : {"safe_fraction", "safe_count", "safe_ci95"}) EXPECT_TRUE(j.contains(key)) << key;
  for (const char* key : {"return", "min_robustness", "safe", "steps", "final_state"}) {
    EXPECT_TRUE(j["episodes"][0].contains(key)) << key;
  }
}

TEST(Cli, LqrRolloutIsSafeAndReportsInterval) {
  const auto r = RunCli("rollout --env pendulum --policy lqr --episodes 200 --seed 1 --threads 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("safe: 200/200 = 100.00% [95% CI 98.17%, 100.00%]"), std::string::npos) << r.out;
}

TEST(Cli, InitAndStepsAreHonoured) {
  const auto r = RunCli("rollout --env pendulum --policy zero --init 0,0 --steps 7 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["episodes"][0]["steps"], 7);
  EXPECT_EQ(j["episodes"][0]["final_state"], nlohmann::json::parse("[0.0, 0.0]"));
}

struct BadInput {
  const char* args;
  const char* message;
};

TEST(Cli, BadInputGivesOneClearLineAndExitCode2) {
  const BadInput cases[] = {
      {"rollout --env cartpole --policy zero", "unknown env 'cartpole'; available: pendulum"},
      {"rollout --env pendulum --policy magic",
       "unknown policy 'magic' for env 'pendulum'; accepted: zero, random, lqr"},
      {"rollout --env pendulum --policy zero --spec \"theta < 1 && omega > 0\"", "unknown variable 'omega'"},
      {"rollout --env pendulum --policy zero --spec \"theta < \"", "spec error at position 9"},
      {"rollout --env pendulum --policy zero --init 0.1", "--init has 1 values but env 'pendulum' has 2 state dims"},
      {"rollout --env pendulum --policy zero --init 0.1,abc", "'abc' is not a number"},
      {"rollout --env pendulum --policy zero --init 0.1,nan", "'nan' is not finite"},
      {"rollout --env pendulum --policy zero --init 0.1,inf", "'inf' is not finite"},
      {"rollout --env pendulum --policy zero --episodes 0", "--episodes 0 must be at least 1"},
      {"rollout --env pendulum --policy zero --episodes many", "--episodes"},
      {"rollout --env pendulum --policy zero --colour red", "--colour"},
      {"rollout --env pendulum --policy zero --env-opt variant=odd",
       "option variant=odd is not accepted; use one of: paper, vrl"},
      {"rollout --env pendulum --policy zero --env-opt colour=red", "unknown option 'colour' for env 'pendulum'"},
      {"rollout --env pendulum --policy zero --semantics fuzzy", "--semantics fuzzy is not accepted"},
      {"rollout --env pendulum --policy zero --delta -1", "delta = -1 must be a positive"},
      {"rollout --env pendulum --policy zero --threads -3", "--threads -3 is negative"},
      {"rollout --env pendulum --policy /nonexistent/file.policy",
       "policy file '/nonexistent/file.policy' does not exist"},
      {"rollout --env pendulum --policy /nonexistent/file.onnx", "unknown policy"},
      {"spec check \"x0 < 1\" --env pendulum --values x9=1", "unknown variable 'x9'"},
      {"spec check \"x0 < 1\" --env pendulum --values x0=1e999", "not a number"},
      {"spec check \"x0 < 1 && x1 < 2\" --env pendulum --values x0=1", "missing variables the spec uses: x1"},
      {"frobnicate", "frobnicate"},
  };
  for (const auto& c : cases) {
    const auto r = RunCli(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << c.args << "\nstderr: " << r.err;
  }
}

TEST(Cli, HelpWorksForEveryCommand) {
  for (const char* cmd : {"--help", "envs --help", "rollout --help", "spec check --help"}) {
    const auto r = RunCli(cmd);
    EXPECT_EQ(r.exit_code, 0) << cmd;
    EXPECT_NE(r.out.find("Usage"), std::string::npos) << cmd << r.out;
  }
}

}  // namespace
}  // namespace advshield
