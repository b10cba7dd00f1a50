#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_test_util.h"

namespace advshield {
namespace {

using testing::RunCli;

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(CeilingCli, LabelsTheUnsafeStatesOfAnAttackAndRefusesMismatchedInputs) {
  const std::string dir = ::testing::TempDir() + "/ceiling_cli";
  std::filesystem::remove_all(dir);
  const auto a = RunCli(
      "attack --env car-platoon-4 --policy lqr --method random --eps 0.45 --filter x1,x2,x4 "
      "--samples 400 --horizon 100 --seed 5 --threads 2 --quiet --out " +
      dir);
  ASSERT_EQ(a.exit_code, 0) << a.err;
  const auto metrics = nlohmann::json::parse(std::ifstream(dir + "/metrics.json"));
  const int64_t unsafe = metrics["attack_random"]["unsafe"];
  ASSERT_GT(unsafe, 5);
  const std::string set = dir + "/attack_random.h5";

  const auto r =
      RunCli("ceiling --env car-platoon-4 --policy lqr --attack " + set + " --threads 2 --json --out " + dir);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["method"], "lp");
  EXPECT_EQ(j["lower_bound"], false);
  EXPECT_EQ(j["tested"], unsafe);
  EXPECT_EQ(j["recoverable"].get<int64_t>() + j["unrecoverable"].get<int64_t>(), unsafe);
  EXPECT_GT(j["recoverable"].get<int64_t>(), 0);
  EXPECT_GT(j["unrecoverable"].get<int64_t>(), 0);
  EXPECT_EQ(j["unknown"], 0);
  EXPECT_EQ(j["certificates_replayed_safe"], j["recoverable"]);
  EXPECT_TRUE(std::filesystem::exists(dir + "/ceiling.h5"));
  EXPECT_EQ(nlohmann::json::parse(Slurp(dir + "/ceiling.json")), j);

  const auto s = RunCli("ceiling --env car-platoon-4 --policy lqr --attack " + set +
                        " --method sampling --max-states 5 --samples 8 --iterations 2 --seed 1 --json");
  ASSERT_EQ(s.exit_code, 0) << s.err;
  const auto js = nlohmann::json::parse(s.out);
  EXPECT_EQ(js["method"], "sampling");
  EXPECT_EQ(js["lower_bound"], true);
  EXPECT_EQ(js["tested"], 5);
  EXPECT_EQ(js["unrecoverable"], 0);  // sampling proves no negative
  EXPECT_LE(js["recoverable"].get<int64_t>(), 5);

  // Killed after 4 of the 5 sampled states (each is journalled before it counts), the run
  // leaves a journal; the rerun takes those states from it and writes what an uninterrupted
  // run writes, then deletes the journal.
  const std::string resumed = dir + "/resumed";
  const std::string sampled = "ceiling --env car-platoon-4 --policy lqr --attack " + set +
                              " --method sampling --max-states 5 --samples 8 --iterations 2 --seed 1 --out " + resumed;
  EXPECT_FALSE(std::filesystem::exists(dir + "/ceiling.journal"));
  const auto killed = RunCli(sampled + " --abort-after-states 4");
  EXPECT_EQ(killed.exit_code, 3) << killed.err;
  EXPECT_TRUE(std::filesystem::exists(resumed + "/ceiling.journal"));
  EXPECT_FALSE(std::filesystem::exists(resumed + "/ceiling.json"));
  const auto again = RunCli(sampled + " --quiet");
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_NE(again.out.find("resuming, 4 states already in"), std::string::npos) << again.out;
  EXPECT_FALSE(std::filesystem::exists(resumed + "/ceiling.journal"));
  auto without_time = [](nlohmann::json j) {
    j.erase("wall_seconds");
    j.erase("resumed_states");
    return j;
  };
  const auto resumed_json = nlohmann::json::parse(Slurp(resumed + "/ceiling.json"));
  EXPECT_EQ(resumed_json["resumed_states"], 4);
  EXPECT_EQ(js["resumed_states"], 0);
  EXPECT_EQ(without_time(resumed_json), without_time(js));
  // Another seed is other work: the journal of a killed seed-1 run is not reused by seed 2.
  ASSERT_EQ(RunCli(sampled + " --abort-after-states 2").exit_code, 3);
  const auto other = RunCli(sampled.substr(0, sampled.find(" --seed 1")) + " --seed 2 --out " + resumed + " --quiet");
  ASSERT_EQ(other.exit_code, 0) << other.err;
  EXPECT_EQ(other.out.find("resuming"), std::string::npos) << other.out;

  // Bad input: exit 2, one line naming the problem, and the files of the good run untouched.
  const std::string before = Slurp(dir + "/ceiling.json");
  const std::pair<std::string, std::string> cases[] = {
      {"ceiling --env pendulum --policy lqr --attack " + set, "made on env 'car-platoon-4'"},
      {"ceiling --env car-platoon-4 --policy 0.5*lqr --attack " + set, "another policy"},
      {"ceiling --env car-platoon-4 --policy lqr --attack " + set + " --window 5000", "window 5000"},
      {"ceiling --env car-platoon-4 --policy lqr --attack " + set + " --method simplex",
       "'--method' must be one of auto, lp, sampling, got simplex"},
      {"ceiling --env car-platoon-4 --policy lqr --attack " + set + " --spec \"x0 < 0.4\"", "is not the spec"},
      {"ceiling --env car-platoon-4 --policy lqr --attack " + dir + "/metrics.json", "metrics.json"},
  };
  for (const auto& [args, message] : cases) {
    const auto b = RunCli(args + " --out " + dir);
    EXPECT_EQ(b.exit_code, 2) << args << "\n" << b.err;
    EXPECT_NE(b.err.find(message), std::string::npos) << args << "\n" << b.err;
  }
  EXPECT_EQ(Slurp(dir + "/ceiling.json"), before);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace advshield
