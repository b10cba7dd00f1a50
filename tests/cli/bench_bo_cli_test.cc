#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "cli_test_util.h"

namespace advshield {
namespace {

using testing::RunCli;

TEST(CliBenchBo, UnknownFunctionIsExitCodeTwoListingTheNames) {
  const auto r = RunCli("bench bo --function sphere --seeds 1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--function 'sphere' is not known"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("branin, hartmann6, rosenbrock10, rosenbrock20, ackley20, ackley50, rosenbrock10s, ackley20s, "
                       "rosenbrock4in40"),
            std::string::npos)
      << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
}

TEST(CliBenchBo, CallsBelowInitialIsExitCodeTwo) {
  const auto r = RunCli("bench bo --function branin --seeds 1 --calls 5 --initial 10");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("'--calls' (5) is below '--initial' (10)"), std::string::npos) << r.err;
}

TEST(CliBenchBo, OtherBadFlagsAreExitCodeTwo) {
  EXPECT_EQ(RunCli("bench bo --function branin --method grid").exit_code, 2);
  EXPECT_EQ(RunCli("bench bo --function branin --seeds 0").exit_code, 2);
  EXPECT_EQ(RunCli("bench bo --function branin --xi -1").exit_code, 2);
  EXPECT_EQ(RunCli("bench bo --function branin --kernel cubic").exit_code, 2);
  EXPECT_EQ(RunCli("bench nosuch").exit_code, 2);
  EXPECT_EQ(RunCli("bench").exit_code, 2);
}

TEST(CliBenchBo, RandomSearchJsonReportsEveryRunAndTheQuartiles) {
  const auto r = RunCli("bench bo --function hartmann6 --method random --seeds 3 --calls 40 --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["runs"].size(), 3u);
  std::vector<double> best;
  for (const auto& run : j["runs"]) {
    best.push_back(run["best"].get<double>());
    EXPECT_GE(run["best"].get<double>(), -3.3224);
    EXPECT_EQ(run["best_x"].size(), 6u);
  }
  std::sort(best.begin(), best.end());
  EXPECT_DOUBLE_EQ(j["best"]["median"].get<double>(), best[1]);
  EXPECT_DOUBLE_EQ(j["best"]["q25"].get<double>(), 0.5 * (best[0] + best[1]));
  EXPECT_DOUBLE_EQ(j["optimum"].get<double>(), -3.3223680114155147);
}

TEST(CliBenchBo, TextOutputHasPerSeedLinesAndSummary) {
  const auto r = RunCli("bench bo --function branin --seeds 2 --calls 12 --initial 10 --candidates 500");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("best value : median"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("cpu seconds: median"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("within 1e-2 of f*:"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace advshield
