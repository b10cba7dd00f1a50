// The CLI on the f16-gcas env.
#include <gtest/gtest.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "cli_test_util.h"

namespace advshield {
namespace {

using testing::RunCli;

TEST(F16Cli, LqrRolloutFromNominalIsSafe) {
  const auto r = RunCli("rollout --env f16-gcas --policy lqr --episodes 1 --env-opt init=nominal --json --quiet");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["safe_count"], 1);
  EXPECT_EQ(j["diverged_count"], 0);
  EXPECT_EQ(j["episodes"][0]["steps"], 2000);
  EXPECT_GT(j["episodes"][0]["min_robustness"].get<double>(), 0.0);
  // After 20 s the aircraft flies level again, above its minimum of ~181 ft.
  EXPECT_GT(j["episodes"][0]["final_state"][11].get<double>(), 181.0);
}

TEST(F16Cli, EnvsListsF16WithPaperDims) {
  const auto r = RunCli("envs --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  bool found = false;
  for (const auto& e : nlohmann::json::parse(r.out)) {
    if (e["name"] != "f16-gcas") continue;
    found = true;
    EXPECT_EQ(e["obs_dim"], 8);
    EXPECT_EQ(e["state_dim"], 16);
    EXPECT_EQ(e["action_dim"], 3);
    EXPECT_EQ(e["horizon"], 2000);
  }
  EXPECT_TRUE(found);
}

TEST(F16Cli, BadOptionIsAnInputError) {
  const auto r = RunCli("rollout --env f16-gcas --policy lqr --env-opt sim=rk4 --quiet");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("sim=rk4"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace advshield
