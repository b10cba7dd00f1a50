#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "cli_test_util.h"

namespace advshield {
namespace {

using testing::RunCli;

TEST(AttackCli, RandomAttackWritesAttackSetAndMetrics) {
  const std::string dir = ::testing::TempDir() + "/attack_cli_random";
  std::filesystem::remove_all(dir);
  const auto r = RunCli(
      "attack --env pendulum --policy lqr --method random --eps-from-initial-set --samples 2000 "
      "--seed 3 --threads 2 --out " +
      dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(std::filesystem::exists(dir + "/attack_random.h5"));
  const auto m = nlohmann::json::parse(std::ifstream(dir + "/metrics.json"));
  const auto& a = m["attack_random"];
  EXPECT_EQ(a["evaluations"], 2000);
  EXPECT_EQ(a["method"], "random");
  const double rate = a["rate"];
  EXPECT_DOUBLE_EQ(rate, a["unsafe"].get<double>() / 2000.0);
  EXPECT_LE(a["ci95"][0].get<double>(), rate);
  EXPECT_GE(a["ci95"][1].get<double>(), rate);
  for (const char* key : {"eps", "filter", "env_steps", "wall_seconds", "cpu_seconds", "diverged"}) {
    EXPECT_TRUE(a.contains(key)) << key;
  }
  EXPECT_NE(r.out.find("unsafe: "), std::string::npos);
  // The same run with one thread gives the same metrics (timings aside).
  const std::string dir1 = dir + "_t1";
  std::filesystem::remove_all(dir1);
  const auto r1 = RunCli(
      "attack --env pendulum --policy lqr --method random --eps-from-initial-set --samples 2000 "
      "--seed 3 --threads 1 --out " +
      dir1);
  ASSERT_EQ(r1.exit_code, 0) << r1.err;
  const auto m1 = nlohmann::json::parse(std::ifstream(dir1 + "/metrics.json"));
  EXPECT_EQ(m1["attack_random"]["unsafe"], a["unsafe"]);
  EXPECT_EQ(m1["attack_random"]["env_steps"], a["env_steps"]);
}

TEST(AttackCli, BadInputIsRejectedWithExitCode2) {
  const std::string out = " --out " + ::testing::TempDir() + "/attack_cli_bad";
  const std::pair<std::string, std::string> cases[] = {
      {"attack --env pendulum --policy lqr --eps 0 --seed 1" + out, "exactly one of --eps"},
      {"attack --env pendulum --policy lqr --eps -0.1 --seed 1" + out, "--eps -0.1 must be a finite number > 0"},
      {"attack --env pendulum --policy lqr --eps nan --seed 1" + out, "--eps"},
      {"attack --env pendulum --policy lqr --eps 0.1 --eps-from-initial-set --seed 1" + out, "exactly one of"},
      {"attack --env pendulum --policy lqr --eps 0.1 --filter x0,x7 --seed 1" + out, "unknown attack dim 'x7'"},
      {"attack --env pendulum --policy lqr --eps 0.1 --method magic --seed 1" + out,
       "--method 'magic' is not known; use random, bo, turbo or hesbo"},
      {"attack --env pendulum --policy lqr --eps 0.1 --method bo --calls 5 --initial 10 --seed 1" + out,
       "'--calls' (5) is below '--initial' (10)"},
      {"attack --env pendulum --policy lqr --eps 0.1 --samples 0 --seed 1" + out, "--samples 0"},
      {"attack --env pendulum --policy lqr --eps 0.1 --horizon 0 --seed 1" + out,
       "'--horizon' must be -1 (the remaining T - k steps) or > 0, got 0"},
      {"attack --env pendulum --policy lqr --eps 0.1 --seed 1 --out /proc/advshield_no",
       "cannot create output directory"},
      {"attack --env pendulum --policy zero --eps 0.1 --nominal-draws 3 --seed 1" + out, "no safe nominal trajectory"},
  };
  for (const auto& [args, message] : cases) {
    const auto r = RunCli(args);
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.err;
    EXPECT_NE(r.err.find(message), std::string::npos) << args << "\nstderr: " << r.err;
  }
}

}  // namespace
}  // namespace advshield
