// advshield report: a run directory's report, --compare, and bad input (exit code 2).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "../report/metrics_fixture.h"
#include "cli_test_util.h"

namespace advshield {
namespace {

using testing::PendulumMetrics;
using testing::RateJson;
using testing::RunCli;
using testing::WriteRunDir;

std::string Dir(const std::string& name) { return ::testing::TempDir() + "/report_cli_" + name; }

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

size_t CountLines(const std::string& s) { return static_cast<size_t>(std::count(s.begin(), s.end(), '\n')); }

TEST(ReportCli, WritesTheReportOfARunAndPrintsItsRow) {
  const std::string dir = WriteRunDir(Dir("run"), PendulumMetrics());
  const auto r = RunCli("report " + dir + " --no-figures");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(CountLines(r.out), 3u) << r.out;  // header, separator, the row
  EXPECT_NE(r.out.find("| pendulum-ddpg | 2/2 | 200 | * | 0.46% (37/8000) [0.33%, 0.64%] | "
                       "8.05% (644/8000) [7.46%, 8.67%] | — | not measured | 97.83% (630/644) [96.38%, 98.81%] | — |"),
            std::string::npos)
      << r.out;
  for (const char* f : {"table.md", "table.csv", "report.md"}) {
    EXPECT_TRUE(std::filesystem::exists(dir + "/" + f)) << f;
  }
  EXPECT_NE(Slurp(dir + "/report.md").find("Figures were turned off"), std::string::npos);
}

TEST(ReportCli, MissingGnuplotIsReportedNotFatal) {
  const std::string dir = WriteRunDir(Dir("nognuplot"), PendulumMetrics());
  const auto r = RunCli("report " + dir + " --gnuplot /nonexistent/gnuplot");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("figures absent: gnuplot is not available: cannot run `/nonexistent/gnuplot"), std::string::npos)
      << r.err;
  EXPECT_NE(Slurp(dir + "/report.md").find("Figures are absent: gnuplot is not available"), std::string::npos);
}

TEST(ReportCli, CompareTwoRuns) {
  auto m2 = PendulumMetrics();
  m2["system"]["victim"] = "zoo/pendulum-ppo/pendulum-ppo.policy";
  m2["run"]["name"] = "pendulum-ppo";
  m2.erase("detector");
  const std::string a = WriteRunDir(Dir("cmp_a"), PendulumMetrics());
  const std::string b = WriteRunDir(Dir("cmp_b"), m2);
  const std::string out = Dir("cmp_out");
  std::filesystem::remove_all(out);
  const auto r = RunCli("report --compare " + a + " " + b + " --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(CountLines(r.out), 4u) << r.out;
  EXPECT_NE(r.out.find("\n| pendulum-ddpg |"), std::string::npos);
  EXPECT_NE(r.out.find("\n| pendulum-ppo |"), std::string::npos);
  EXPECT_EQ(Slurp(out + "/table.md"), r.out);
  EXPECT_EQ(CountLines(Slurp(out + "/table.csv")), 3u);
  // Without --out only stdout.
  const auto r2 = RunCli("report --compare " + a + " " + b);
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  EXPECT_EQ(r2.out, r.out);
}

TEST(ReportCli, CompareWithTransferMatrix) {
  const std::string a = WriteRunDir(Dir("tr_a"), PendulumMetrics());
  const std::string t = Dir("tr_transfer.json");
  std::ofstream(t) << testing::TransferJson().dump();
  const std::string out = Dir("tr_out");
  std::filesystem::remove_all(out);
  const auto r = RunCli("report --compare " + a + " --transfer " + t + " --out " + out + " --gnuplot /nonexistent/gp");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("| pendulum-ddpg | 100.00% (644/644) [99.43%, 100.00%] | 50.00% (322/644) [46.07%, 53.93%] |"),
            std::string::npos)
      << r.out;
  const std::string md = Slurp(out + "/transfer.md");
  EXPECT_NE(md.find("# Transferability: pendulum"), std::string::npos);
  EXPECT_NE(md.find("| lqr | 0.00% (0/50) [0.00%, 7.11%] | 10.00% (5/50) [3.33%, 21.81%] |"), std::string::npos);
  EXPECT_NE(md.find("Figures are absent: gnuplot is not available: cannot run `/nonexistent/gp"), std::string::npos)
      << md;
  // A malformed transfer.json is bad input.
  std::ofstream(t) << "{\"victims\": [\"a\", \"b\"], \"matrix\": [[]]}";
  const auto bad = RunCli("report --compare " + a + " --transfer " + t);
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find(t + ": \"matrix\" must be a list of 2 rows (one per victim), got 1 rows"), std::string::npos)
      << bad.err;
}

TEST(ReportCli, BadInputIsRejectedWithExitCode2) {
  const std::string missing = Dir("missing");
  std::filesystem::remove_all(missing);
  const std::string notjson = Dir("notjson");
  std::filesystem::remove_all(notjson);
  std::filesystem::create_directories(notjson);
  std::ofstream(notjson + "/metrics.json") << "{\"system\": {\"env\": \"pendulum\",";
  const std::string nosystem = WriteRunDir(Dir("nosystem"), {{"run", {{"name", "x"}}}});
  auto badrate = PendulumMetrics();
  badrate["attacks"]["bo"]["total"] = "8000";
  const std::string badtype = WriteRunDir(Dir("badtype"), badrate);
  const std::string good = WriteRunDir(Dir("good"), PendulumMetrics());
  const std::pair<std::string, std::string> cases[] = {
      {"report " + missing, "run directory '" + missing + "' does not exist"},
      {"report " + notjson, notjson + "/metrics.json is not valid JSON: parse error"},
      {"report " + nosystem, nosystem + "/metrics.json has no \"system\" object"},
      {"report " + badtype, badtype + "/metrics.json: attacks.bo.total is \"8000\", expected an integer"},
      {"report --compare " + good + " " + missing, "run directory '" + missing + "' does not exist"},
      {"report " + good + " " + good, "takes one RUN_DIR, got 2; use --compare"},
      {"report", "needs a RUN_DIR"},
      {"report " + good + " --transfer " + missing + "/transfer.json", missing + "/transfer.json not found"},
  };
  for (const auto& [args, message] : cases) {
    const auto r = RunCli(args + " --no-figures");
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.err;
    EXPECT_NE(r.err.find(message), std::string::npos) << args << "\nstderr: " << r.err;
    EXPECT_EQ(CountLines(r.err), 1u) << args << "\nstderr: " << r.err;
  }
}

}  // namespace
}  // namespace advshield
