// The report module: table cells from a documented metrics.json, CSV columns, missing
// sections, comparison, transfer.json, figures with and without a working gnuplot.
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "advshield/core/error.h"
#include "advshield/io/files.h"
#include "advshield/report/report.h"
#include "metrics_fixture.h"

namespace advshield::report {
namespace {

using advshield::testing::PendulumMetrics;
using advshield::testing::RateJson;
using advshield::testing::TransferJson;
using advshield::testing::WriteRunDir;

using json = nlohmann::json;
const std::string kDash = kMissingCell;

std::string TempDir(const std::string& name) { return ::testing::TempDir() + "/report_test_" + name; }

std::map<std::string, std::string> CellsByColumn(const TableRow& row) {
  const auto cols = MarkdownColumns();
  const auto cells = MarkdownCells(row);
  EXPECT_EQ(cols.size(), cells.size());
  std::map<std::string, std::string> m;
  for (size_t i = 0; i < cols.size() && i < cells.size(); ++i) m[cols[i]] = cells[i];
  return m;
}

std::vector<std::string> SplitCsvLine(const std::string& line) {
  // The fixture has no quoted fields.
  std::vector<std::string> out;
  std::string field;
  std::istringstream in(line);
  while (std::getline(in, field, ',')) out.push_back(field);
  if (!line.empty() && line.back() == ',') out.push_back("");
  return out;
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

bool StartsWithPng(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char sig[8] = {};
  in.read(sig, 8);
  return in.gcount() == 8 && std::string(sig, 8) == std::string("\x89PNG\r\n\x1a\n", 8);
}

std::string ThrownMessage(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no InputError)";
}

TEST(ReportFormat, PercentNumberDuration) {
  EXPECT_EQ(FormatPercent(0.0805), "8.05%");
  EXPECT_EQ(FormatPercent(1.0), "100.00%");
  EXPECT_EQ(FormatPercent(-1e-9), "0.00%");
  EXPECT_EQ(FormatPercent(std::nan("")), "nan%");
  EXPECT_EQ(FormatNumber(-152.34), "-152.3");
  EXPECT_EQ(FormatNumber(40.12), "40.12");
  EXPECT_EQ(FormatNumber(0.123456), "0.1235");
  EXPECT_EQ(FormatNumber(0.0), "0");
  EXPECT_EQ(FormatDuration(42.04), "42.0 s");
  EXPECT_EQ(FormatDuration(734.2), "12 min 14 s");
  EXPECT_EQ(FormatDuration(3725.0), "1 h 02 min");
  RateValue r{0.0805, 644, 8000, 0.07462932363606385, 0.08667835975930341};
  EXPECT_EQ(FormatRateCell(r), "8.05% (644/8000) [7.46%, 8.67%]");
  r.lo = r.hi = std::nan("");
  EXPECT_EQ(FormatRateCell(r), "8.05% (644/8000)");
  EXPECT_EQ(FormatRateCell(RateValue{0.0, 0, 0, 0.0, 1.0}), "n/a (0/0)");
}

TEST(ReportTable, VictimAndBenchmarkNames) {
  EXPECT_EQ(VictimName("zoo/pendulum-ddpg/pendulum-ddpg.policy"), "pendulum-ddpg");
  EXPECT_EQ(VictimName("model.pt"), "model");
  EXPECT_EQ(VictimName("lqr"), "lqr");
  EXPECT_EQ(VictimName("0.35*lqr"), "0.35*lqr");
  EXPECT_EQ(VictimName("0.5*zoo/x/ddpg.policy"), "0.5*ddpg");
  EXPECT_EQ(BenchmarkName("pendulum", "zoo/pendulum-ddpg/pendulum-ddpg.policy"), "pendulum-ddpg");
  EXPECT_EQ(BenchmarkName("car-platoon-4", "runs/a/ddpg.policy"), "car-platoon-4-ddpg");
  EXPECT_EQ(BenchmarkName("pendulum", "0.35*lqr"), "pendulum-0.35*lqr");
}

TEST(ReportTable, RowCellsOfTheFixture) {
  const TableRow row = TableRowFromMetrics(PendulumMetrics(), "fixture/metrics.json");
  auto c = CellsByColumn(row);
  EXPECT_EQ(c["benchmark"], "pendulum-ddpg");
  EXPECT_EQ(c["dims"], "2/2");
  EXPECT_EQ(c["T"], "200");
  EXPECT_EQ(c["eps"], "*");
  EXPECT_EQ(c["rand. attack"], "0.46% (37/8000) [0.33%, 0.64%]");
  EXPECT_EQ(c["BO attack"], "8.05% (644/8000) [7.46%, 8.67%]");
  EXPECT_EQ(c["defense succ."], "97.83% (630/644) [96.38%, 98.81%]");
  EXPECT_EQ(c["attack improvement"], "94.72% (644 \xE2\x86\x92 34 unsafe)");
  EXPECT_EQ(c["BO attack (shielded)"], "0.42% (34/8000) [0.29%, 0.59%]");
  EXPECT_EQ(c["return orig."], "-152.3 \xC2\xB1 40.12");
  EXPECT_EQ(c["return shielded"], "-160.2 \xC2\xB1 42.3");
  EXPECT_EQ(c["return change"], "-5.17%");
  EXPECT_EQ(c["interventions"], "2.62% (5240/200000) [2.55%, 2.69%]");
  EXPECT_EQ(c["C"], "0.1");
  EXPECT_EQ(c["det. acc."], "97.30%");
  EXPECT_EQ(c["det. AUC"], "0.9912");
  EXPECT_EQ(c["wall time"], "12 min 14 s");
  EXPECT_EQ(c["ceiling"], "not measured");  // a defense rate is never shown without its ceiling

  const std::string md = MarkdownTable(std::span<const TableRow>(&row, 1));
  const auto lines = Lines(md);
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_EQ(lines[0].rfind("| benchmark | dims | T | eps | rand. attack | BO attack | nominal margin | ceiling | "
                           "defense succ. | defense of recoverable | attack improvement |",
                           0),
            0u);
  EXPECT_NE(lines[2].find("| 8.05% (644/8000) [7.46%, 8.67%] |"), std::string::npos);
}

TEST(ReportTable, NumericEpsAndFallbacks) {
  auto m = PendulumMetrics();
  m["system"]["eps"] = 0.001;
  m["run"].erase("wall_seconds");             // falls back to the sum of the stages
  m["performance"].erase("relative_change");  // recomputed from the means
  m["attack_improvement"].erase("value");     // recomputed from the counts
  m["attacks"]["bo"].erase("ci95");           // recomputed by Clopper-Pearson
  m["attacks"]["bo"].erase("rate");
  const TableRow row = TableRowFromMetrics(m, "m.json");
  auto c = CellsByColumn(row);
  EXPECT_EQ(c["eps"], "0.001");
  EXPECT_EQ(c["BO attack"], "8.05% (644/8000) [7.46%, 8.67%]");
  EXPECT_EQ(c["return change"], "-5.17%");
  EXPECT_EQ(c["attack improvement"], "94.72% (644 \xE2\x86\x92 34 unsafe)");
  ASSERT_TRUE(row.wall_seconds.has_value());
  EXPECT_NEAR(*row.wall_seconds, 0.4 + 12.5 + 210.0 + 95.0, 1e-9);
}

TEST(ReportTable, CsvHasOneNumericColumnPerQuantity) {
  const TableRow row = TableRowFromMetrics(PendulumMetrics(), "m.json");
  const auto lines = Lines(CsvTable(std::span<const TableRow>(&row, 1)));
  ASSERT_EQ(lines.size(), 2u);
  const auto header = SplitCsvLine(lines[0]);
  const auto values = SplitCsvLine(lines[1]);
  ASSERT_EQ(header.size(), values.size());
  ASSERT_EQ(header, CsvColumns());
  std::map<std::string, std::string> v;
  for (size_t i = 0; i < header.size(); ++i) v[header[i]] = values[i];
  EXPECT_EQ(v["benchmark"], "pendulum-ddpg");
  EXPECT_EQ(v["eps"], "");
  EXPECT_EQ(v["eps_initial_set"], "1");
  EXPECT_EQ(v["horizon"], "200");
  EXPECT_EQ(v["bo_rate"], "0.0805");
  EXPECT_EQ(v["bo_count"], "644");
  EXPECT_EQ(v["bo_total"], "8000");
  EXPECT_NEAR(std::stod(v["bo_lo"]), 0.07462932363606385, 1e-12);
  EXPECT_NEAR(std::stod(v["bo_hi"]), 0.08667835975930341, 1e-12);
  EXPECT_EQ(v["random_count"], "37");
  EXPECT_EQ(v["defense_count"], "630");
  EXPECT_EQ(v["defense_total"], "644");
  EXPECT_NEAR(std::stod(v["attack_improvement"]), 0.9472049689440993, 1e-12);
  EXPECT_EQ(v["u_original"], "644");
  EXPECT_EQ(v["return_original_mean"], "-152.34");
  EXPECT_EQ(v["return_shielded_std"], "42.3");
  EXPECT_NEAR(std::stod(v["return_relative_change"]), -0.0516607588289353, 1e-12);
  EXPECT_EQ(v["interventions_count"], "5240");
  EXPECT_EQ(v["detector_auc"], "0.9912");
  EXPECT_EQ(v["detector_tpr_count"], "1820");
  EXPECT_EQ(v["threshold_c"], "0.1");
  EXPECT_EQ(v["wall_seconds"], "734.2");
}

TEST(ReportTable, MissingSectionsGiveDashes) {
  nlohmann::json m;
  m["system"] = PendulumMetrics()["system"];
  m["attacks"] = {{"random", RateJson(37, 8000)}};
  const TableRow row = TableRowFromMetrics(m, "m.json");
  auto c = CellsByColumn(row);
  EXPECT_EQ(c["rand. attack"], "0.46% (37/8000) [0.33%, 0.64%]");
  for (const char* col : {"BO attack", "defense succ.", "attack improvement", "return orig.", "return change",
                          "interventions", "C", "det. acc.", "det. AUC", "wall time"}) {
    EXPECT_EQ(c[col], kDash) << col;
  }
  // CSV: missing values are empty fields.
  const auto lines = Lines(CsvTable(std::span<const TableRow>(&row, 1)));
  const auto values = SplitCsvLine(lines[1]);
  const auto header = CsvColumns();
  ASSERT_EQ(values.size(), header.size());
  for (size_t i = 0; i < header.size(); ++i) {
    if (header[i] == "bo_rate" || header[i] == "defense_count" || header[i] == "wall_seconds") {
      EXPECT_EQ(values[i], "") << header[i];
    }
  }
  // A report of such a run says which sections are absent.
  FigureSet none;
  const std::string md = RenderReportMarkdown(MetricsFromJson(m, "m.json"), "m.json", none, nullptr);
  EXPECT_NE(md.find("## Detector\n\nNot in this run"), std::string::npos) << md;
  EXPECT_NE(md.find("## C sweep\n\nNot in this run"), std::string::npos);
  EXPECT_NE(md.find("## Features\n\nNot in this run"), std::string::npos);
  EXPECT_NE(md.find("Figures were turned off"), std::string::npos);
}

TEST(ReportTable, MalformedValuesNameFileAndKey) {
  auto m = PendulumMetrics();
  m["attacks"]["bo"]["count"] = "many";
  EXPECT_EQ(ThrownMessage([&] { TableRowFromMetrics(m, "run/metrics.json"); }),
            "run/metrics.json: attacks.bo.count is \"many\", expected an integer");
  m = PendulumMetrics();
  m["defense"]["count"] = 700;
  EXPECT_NE(ThrownMessage([&] {
              TableRowFromMetrics(m, "run/metrics.json");
            }).find("run/metrics.json: defense has count 700 and total 644"),
            std::string::npos);
  m = PendulumMetrics();
  m["system"]["horizon"] = 2.5;
  EXPECT_NE(ThrownMessage([&] { TableRowFromMetrics(m, "x.json"); }).find("system.horizon is 2.5, expected an integer"),
            std::string::npos);
  m = PendulumMetrics();
  m.erase("system");
  EXPECT_NE(ThrownMessage([&] { TableRowFromMetrics(m, "x.json"); }).find("x.json has no \"system\" object"),
            std::string::npos);
}

// The typed schema: every section of the documented file has a field, nothing is lost from
// reading to writing (module details and nulls included), and the version is checked.
TEST(ReportMetrics, TheTypedFileRoundTripsAndKeepsItsDetails) {
  auto j = PendulumMetrics();
  j["detector"]["settings"] = {{"trees", 20}, {"depth", nullptr}};  // a module's own details
  j["defense"]["interventions"] = 771;                              // extra keys of a rate object
  j["attack_improvement"]["value"] = nullptr;                       // undefined: null, kept
  j["future_section"] = {{"a", 1}};
  const Metrics m = MetricsFromJson(j, "run/metrics.json");
  EXPECT_EQ(m.schema_version, 0);  // the fixture predates the key
  ASSERT_TRUE(m.defense.has_value());
  EXPECT_EQ(m.defense->count, 630);
  EXPECT_EQ(m.defense->total, 644);
  ASSERT_NE(m.Attack("bo"), nullptr);
  EXPECT_EQ(m.Attack("bo")->unsafe.count, 644);
  EXPECT_EQ(m.Attack("ceiling"), nullptr);
  ASSERT_TRUE(m.detector && m.detector->HeldOut());
  EXPECT_DOUBLE_EQ(*m.detector->HeldOut()->auc, 0.9912);
  EXPECT_FALSE(m.attack_improvement->value.has_value());
  EXPECT_TRUE(m.system.eps_initial_set);
  json expected = j;
  expected["schema_version"] = kMetricsSchemaVersion;
  // Through text, as a file is: NaN and integers compare as they are written.
  EXPECT_EQ(json::parse(MetricsToJson(m).dump()), json::parse(expected.dump()));
  EXPECT_EQ(MetricsToJson(MetricsFromJson(MetricsToJson(m), "again")), MetricsToJson(m));

  j["schema_version"] = kMetricsSchemaVersion + 1;
  EXPECT_NE(ThrownMessage([&] { MetricsFromJson(j, "new.json"); }).find("new.json: schema_version 2"),
            std::string::npos);
  j = PendulumMetrics();
  j["features"]["importance"] = {0.5};
  EXPECT_NE(ThrownMessage([&] { MetricsFromJson(j, "x.json"); }).find("as long as features.names"), std::string::npos);
  j = PendulumMetrics();
  j["ceiling"] = {{"window", "forever"}};
  EXPECT_NE(ThrownMessage([&] { MetricsFromJson(j, "x.json"); }).find("ceiling.window is \"forever\""),
            std::string::npos);
}

TEST(ReportTable, CeilingColumnsAndSection) {
  auto m = PendulumMetrics();
  m["system"]["nominal_margin"] = 0.0125;
  m["ceiling"] = {{"method", "sampling"},
                  {"window", "attack"},
                  {"lower_bound", true},
                  {"unsafe_total", 644},
                  {"tested", 200},
                  {"recoverable", 150},
                  {"unrecoverable", 0},
                  {"unknown", 50},
                  {"certificates_replayed_safe", 150},
                  {"ceiling", {{"count", 150}, {"total", 200}, {"rate", 0.75}, {"ci95", {0.6843, 0.8087}}}}};
  m["defense_against_ceiling"] = {
      {"defense_of_recoverable", {{"count", 141}, {"total", 150}, {"rate", 0.94}, {"ci95", {0.8892, 0.9723}}}},
      {"ceiling_lower_bound", true},
      {"saved_unrecoverable", 0},
      {"saved_unknown", 12},
      {"lost",
       {{"count", 9},
        {"detector_silent", 4},
        {"fallback_failed", 5},
        {"fallback_flew_most", 3},
        {"victim_flew_most", 2},
        {"states", {{{"eval_index", 17}, {"k", 3}, {"margin", 0.25}, {"interventions", 150}, {"steps", 200}}}}}}};
  const TableRow row = TableRowFromMetrics(m, "m.json");
  auto c = CellsByColumn(row);
  EXPECT_EQ(c["nominal margin"], "0.0125");
  EXPECT_EQ(c["ceiling"], "\xE2\x89\xA5 75.00% (150/200) [68.43%, 80.87%]");  // a lower bound
  EXPECT_EQ(c["defense of recoverable"], "94.00% (141/150) [88.92%, 97.23%]");
  FigureSet none;
  const std::string md = RenderReportMarkdown(MetricsFromJson(m, "m.json"), "m.json", none, nullptr);
  EXPECT_NE(md.find("- Tested: 200 of 644 unsafe BO states; recoverable 150, unrecoverable 0, unknown 50"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("- Recoverable states lost: 9 (detector never fired: 4; fallback took over and failed: 5)"),
            std::string::npos);
  EXPECT_NE(md.find("at least half of the steps up to the violation in 3 (the fallback itself failed"),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("fewer in 2 (the detector handed control back"), std::string::npos);
  EXPECT_NE(md.find("| 17 | 3 | 0.25 | 200 | 150 (75%) |"), std::string::npos) << md;
  EXPECT_NE(md.find("could not certify: 12"), std::string::npos);
  EXPECT_EQ(md.find("replayed only on the states the ceiling tested"), std::string::npos);
  // A defense replayed only on the ceiling's states says so in the table and the report.
  m["defense_states"] = "ceiling";
  c = CellsByColumn(TableRowFromMetrics(m, "m.json"));
  EXPECT_NE(c["defense succ."].find(" (ceiling's states)"), std::string::npos) << c["defense succ."];
  EXPECT_NE(RenderReportMarkdown(MetricsFromJson(m, "m.json"), "m.json", none, nullptr)
                .find("replayed only on the states the ceiling tested"),
            std::string::npos);
  // Replayed only on the recoverable ones, it says that, and that the others were not replayed.
  m["defense_states"] = "recoverable";
  m["defense_against_ceiling"].erase("saved_unrecoverable");
  m["defense_against_ceiling"].erase("saved_unknown");
  c = CellsByColumn(TableRowFromMetrics(m, "m.json"));
  EXPECT_NE(c["defense succ."].find(" (recoverable states)"), std::string::npos) << c["defense succ."];
  const std::string recoverable_md = RenderReportMarkdown(MetricsFromJson(m, "m.json"), "m.json", none, nullptr);
  EXPECT_NE(recoverable_md.find("replayed only on the states the ceiling labelled recoverable"), std::string::npos)
      << recoverable_md;
  EXPECT_NE(recoverable_md.find("States not labelled recoverable: not replayed"), std::string::npos);
  EXPECT_EQ(recoverable_md.find("could not certify"), std::string::npos);
  // Without a ceiling the section says the defense rate cannot be read against one.
  const std::string plain = RenderReportMarkdown(MetricsFromJson(PendulumMetrics(), "m.json"), "m.json", none, nullptr);
  EXPECT_NE(plain.find("The ceiling was not measured in this run"), std::string::npos);
}

TEST(ReportMarkdown, SectionsOfTheFixture) {
  FigureSet none;
  const std::string md = RenderReportMarkdown(MetricsFromJson(PendulumMetrics(), "m.json"), "m.json", none, nullptr);
  // Stages in pipeline order although JSON objects are unordered (nlohmann sorts keys).
  const auto nominal = md.find("| nominal | 0.4 s | ran |");
  const auto random = md.find("| attack_random | 12.5 s | ran |");
  const auto bo = md.find("| attack_bo | 3 min 30 s | skipped (inputs unchanged) |");
  const auto detector = md.find("| detector | 1 min 35 s | ran |");
  ASSERT_NE(nominal, std::string::npos) << md;
  EXPECT_LT(nominal, random);
  EXPECT_LT(random, bo);
  EXPECT_LT(bo, detector);
  // Accuracy 0.973 of 4000 held-out observations is 3892 of them (interval from scipy).
  EXPECT_NE(md.find("| held-out accuracy | 97.30% (3892/4000) [96.75%, 97.78%] |"), std::string::npos);
  EXPECT_NE(md.find("| true-positive rate (unsafe flagged) | 95.79% (1820/1900) [94.79%, 96.65%] |"),
            std::string::npos);
  EXPECT_NE(
      md.find(
          "| BO, on the victim | 8.05% (644/8000) [7.46%, 8.67%] | — | — | 1600000 | 3 min 30 s | 6 min 55 s | 200 |"),
      std::string::npos);
  EXPECT_NE(md.find("| original | -152.3 | 40.12 | 97.20% (972/1000) [95.98%, 98.13%] |"), std::string::npos);
  EXPECT_NE(md.find("1 - U_shielded / U_original = 1 - 34 / 644"), std::string::npos);
  EXPECT_NE(md.find("| victim | zoo/pendulum-ddpg/pendulum-ddpg.policy (mlp 2-64-64-1 relu (ddpg)) |"),
            std::string::npos);
  EXPECT_NE(md.find("| eps | * (the benchmark's initial-state box) |"), std::string::npos);

  // A list of stages is accepted in its own order; a zero U_original gives no percentage.
  auto m = PendulumMetrics();
  m["stages"] = {{{"name", "detector"}, {"wall_seconds", 2.0}, {"skipped", false}},
                 {{"name", "nominal"}, {"wall_seconds", 1.0}}};
  m["run"].erase("wall_seconds");
  m["attack_improvement"] = {{"u_original", 0}, {"u_shielded", 0}, {"value", "nan"}};
  const std::string md2 = RenderReportMarkdown(MetricsFromJson(m, "m.json"), "m.json", none, nullptr);
  EXPECT_LT(md2.find("| detector | 2.0 s | ran |"), md2.find("| nominal | 1.0 s | \xE2\x80\x94 |"));
  const auto row = TableRowFromMetrics(m, "m.json");
  EXPECT_EQ(CellsByColumn(row)["attack improvement"], "n/a (no unsafe state on the victim)");
  m["attack_improvement"]["value"] = nullptr;
  EXPECT_EQ(CellsByColumn(TableRowFromMetrics(m, "m.json"))["attack improvement"],
            "n/a (no unsafe state on the victim)");
  EXPECT_EQ(CellsByColumn(row)["wall time"], "3.0 s");
}

TEST(ReportMarkdown, DetectorSectionAsDetectorTrainWritesIt) {
  // docs/detector.md: "held_out" instead of "test", rate objects with "value", confusion
  // counts, train_rows / test_rows, train_margin_range, the threshold inside held_out.
  auto m = PendulumMetrics();
  auto tpr = RateJson(1820, 1900);
  tpr["value"] = tpr["rate"];
  tpr.erase("rate");
  auto fpr = RateJson(40, 2100);
  fpr["value"] = fpr["rate"];
  fpr.erase("rate");
  m["detector"] = {{"kind", "forest"},
                   {"data", {"bo"}},
                   {"rows", 24000},
                   {"train_rows", 20000},
                   {"train_unsafe", 7600},
                   {"test_rows", 4000},
                   {"test_unsafe", 1900},
                   {"held_out",
                    {{"n", 4000},
                     {"tp", 1820},
                     {"fp", 40},
                     {"tn", 2060},
                     {"fn", 80},
                     {"accuracy", 0.97},
                     {"tpr", tpr},
                     {"fpr", fpr},
                     {"auc", nullptr},
                     {"threshold", 0.25}}},
                   {"train_margin_range", {-0.8, 0.9}},
                   {"wall_seconds", 3.5}};
  const TableRow row = TableRowFromMetrics(m, "m.json");
  auto c = CellsByColumn(row);
  EXPECT_EQ(c["det. acc."], "97.00%");
  EXPECT_EQ(c["det. AUC"], kDash);  // null: one class only
  EXPECT_EQ(c["C"], "0.25");
  FigureSet none;
  const std::string md = RenderReportMarkdown(MetricsFromJson(m, "m.json"), "m.json", none, nullptr);
  EXPECT_NE(md.find("| training observations | 20000 (7600 unsafe) |"), std::string::npos) << md;
  EXPECT_NE(md.find("| held-out observations | 4000 (1900 unsafe) |"), std::string::npos);
  EXPECT_NE(md.find("| held-out accuracy | 97.00% (3880/4000) [96.42%, 97.51%] |"), std::string::npos);
  EXPECT_NE(md.find("| true-positive rate (unsafe flagged) | 95.79% (1820/1900) [94.79%, 96.65%] |"),
            std::string::npos);
  EXPECT_NE(md.find("| margin range [l, h] of the C sweep | [-0.8, 0.9] |"), std::string::npos);
  // C sweep entries with "safe" (as `advshield evaluate` writes them) get a column.
  EXPECT_EQ(md.find("| interventions | safe rollouts |"), std::string::npos);
  m["c_sweep"][0]["safe"] = RateJson(972, 1000);
  const std::string md2 = RenderReportMarkdown(MetricsFromJson(m, "m.json"), "m.json", none, nullptr);
  EXPECT_NE(md2.find("| C | defense success | return mean \xC2\xB1 std | interventions | safe rollouts |"),
            std::string::npos);
  EXPECT_NE(md2.find("| 0.50% (1000/200000) [0.47%, 0.53%] | 97.20% (972/1000) [95.98%, 98.13%] |"), std::string::npos);
  EXPECT_NE(md2.find("| 1.00% (2000/200000) [0.96%, 1.04%] | \xE2\x80\x94 |"), std::string::npos);
}

TEST(ReportFiles, ReadMetricsErrors) {
  const std::string dir = TempDir("bad");
  std::filesystem::remove_all(dir);
  EXPECT_NE(ThrownMessage([&] { ReadTableRow(dir); }).find("run directory '" + dir + "' does not exist"),
            std::string::npos);
  std::filesystem::create_directories(dir);
  EXPECT_NE(ThrownMessage([&] { ReadTableRow(dir); }).find(dir + "/metrics.json not found"), std::string::npos);
  std::ofstream(dir + "/metrics.json") << "{\"system\": ";
  EXPECT_NE(ThrownMessage([&] { ReadTableRow(dir); }).find(dir + "/metrics.json is not valid JSON: parse error"),
            std::string::npos);
  std::ofstream(dir + "/metrics.json") << "{\"run\": {}}";
  EXPECT_NE(ThrownMessage([&] { ReadTableRow(dir); }).find(dir + "/metrics.json has no \"system\" object"),
            std::string::npos);
}

TEST(ReportFiles, CompareTwoRunsGivesTwoRows) {
  auto m2 = PendulumMetrics();
  m2["system"]["victim"] = "zoo/pendulum-ppo/pendulum-ppo.policy";
  m2["run"]["name"] = "pendulum-ppo";
  m2["attacks"]["bo"] = RateJson(1748, 8000);
  m2.erase("features");
  const std::string a = WriteRunDir(TempDir("cmp_a"), PendulumMetrics());
  const std::string b = WriteRunDir(TempDir("cmp_b"), m2);
  const auto rows = CompareRuns({a, b});
  ASSERT_EQ(rows.size(), 2u);
  const auto md = Lines(MarkdownTable(rows));
  ASSERT_EQ(md.size(), 4u);
  EXPECT_EQ(md[2].rfind("| pendulum-ddpg |", 0), 0u);
  EXPECT_EQ(md[3].rfind("| pendulum-ppo |", 0), 0u);
  EXPECT_NE(md[3].find("21.85% (1748/8000) [20.95%, 22.77%]"), std::string::npos) << md[3];
  const std::string out = TempDir("cmp_out");
  std::filesystem::remove_all(out);
  const auto files = WriteTables(out, rows);
  ASSERT_EQ(files.size(), 2u);
  EXPECT_EQ(Lines(ReadFile(out + "/table.csv")).size(), 3u);
  EXPECT_EQ(ReadFile(out + "/table.md"), MarkdownTable(rows));
}

TEST(ReportTransfer, ParsesAndRendersTheMatrix) {
  const auto t = TransferFromJson(TransferJson(), "transfer.json");
  ASSERT_EQ(t.victims.size(), 3u);
  EXPECT_EQ(t.env, "pendulum");
  EXPECT_EQ(t.matrix[0][1].count, 322);
  const auto md = Lines(TransferMarkdown(t));
  ASSERT_EQ(md.size(), 5u);
  EXPECT_NE(md[2].find("| pendulum-ddpg | 100.00% (644/644) [99.43%, 100.00%] | 50.00% (322/644) [46.07%, 53.93%] |"),
            std::string::npos)
      << md[2];
  EXPECT_NE(md[3].find("2.50% (10/400) [1.21%, 4.55%]"), std::string::npos);
  auto bad = TransferJson();
  bad["matrix"][1].erase(2);
  EXPECT_EQ(ThrownMessage([&] { TransferFromJson(bad, "t.json"); }),
            "t.json: matrix[1] must hold 3 rate objects (one per victim), got 2");
  bad = TransferJson();
  bad["matrix"][2][0] = 0.5;
  EXPECT_EQ(ThrownMessage([&] { TransferFromJson(bad, "t.json"); }),
            "t.json: matrix[2][0] is 0.5, expected a rate object {\"count\", \"total\", \"rate\", \"ci95\"}");
  bad = TransferJson();
  bad.erase("victims");
  EXPECT_NE(ThrownMessage([&] { TransferFromJson(bad, "t.json"); }).find("t.json has no \"victims\""),
            std::string::npos);
}

TEST(ReportRun, WritesTablesReportAndPngFiguresWithGnuplot) {
  if (!DetectGnuplot("gnuplot").available) GTEST_SKIP() << "no gnuplot: " << DetectGnuplot("gnuplot").problem;
  const auto info = DetectGnuplot("gnuplot");
  const std::string dir = WriteRunDir(TempDir("run"), PendulumMetrics());
  std::ofstream(dir + "/transfer.json") << TransferJson().dump();
  const RunReport r = WriteRunReport(dir, ReportOptions{});
  EXPECT_EQ(r.row.benchmark, "pendulum-ddpg");
  ASSERT_TRUE(r.figures.absent_reason.empty()) << r.figures.absent_reason;
  ASSERT_EQ(r.figures.figures.size(), 5u);
  const std::string report = ReadFile(dir + "/report.md");
  for (const char* name : {"c_sweep", "performance", "features", "features_sweep", "transfer"}) {
    const Figure* f = r.figures.Find(name);
    ASSERT_NE(f, nullptr) << name;
    EXPECT_TRUE(f->ok) << name << ": " << f->problem;
    const std::string path = dir + "/" + f->file;
    ASSERT_TRUE(std::filesystem::exists(path)) << path;
    if (info.extension == "png") {
      EXPECT_TRUE(StartsWithPng(path)) << path;
    }
    EXPECT_TRUE(std::filesystem::exists(dir + "/figures/" + name + ".gp"));
    EXPECT_TRUE(std::filesystem::exists(dir + "/figures/" + name + ".dat"));
    EXPECT_NE(report.find("](figures/" + std::string(name) + "." + info.extension + ")"), std::string::npos) << name;
  }
  EXPECT_NE(report.find("# advshield report: pendulum-ddpg"), std::string::npos);
  EXPECT_NE(report.find("| 8.05% (644/8000) [7.46%, 8.67%] |"), std::string::npos);
  EXPECT_NE(report.find("| attack_bo | 3 min 30 s | skipped (inputs unchanged) |"), std::string::npos);
  EXPECT_NE(report.find("| 1 | omega | 0.7000 |"), std::string::npos);  // sorted by importance
  EXPECT_NE(report.find("| 50.00% | omega | 6.25% (500/8000) [5.73%, 6.80%] |"), std::string::npos);
  EXPECT_NE(report.find("| -0.9 | 62.11% (400/644) [58.24%, 65.87%] |"), std::string::npos) << report;
  EXPECT_NE(report.find("## Transferability"), std::string::npos);
  EXPECT_EQ(ReadFile(dir + "/table.md"), MarkdownTable(std::span<const TableRow>(&r.row, 1)));
  EXPECT_TRUE(std::filesystem::exists(dir + "/table.csv"));
}

TEST(ReportRun, FigureLabelsWithQuotesAndUnderscores) {
  if (!DetectGnuplot("gnuplot").available) GTEST_SKIP() << "no gnuplot";
  nlohmann::json m;
  m["system"] = PendulumMetrics()["system"];
  m["features"] = {{"names", {"it's", "x_dot", "a\\b \"c\""}}, {"importance", {0.2, 0.5, 0.3}}};
  const std::string dir = WriteRunDir(TempDir("labels"), m);
  const RunReport r = WriteRunReport(dir, ReportOptions{});
  ASSERT_EQ(r.figures.figures.size(), 1u);
  EXPECT_TRUE(r.figures.figures[0].ok) << r.figures.figures[0].problem;
  EXPECT_NE(ReadFile(dir + "/figures/features.gp").find("'it''s' 2"), std::string::npos);
  auto t = TransferJson();
  t["victims"][0] = "a|b";
  EXPECT_NE(TransferMarkdown(TransferFromJson(t, "t.json")).find("| a\\|b |"), std::string::npos);
}

TEST(ReportRun, MissingGnuplotStillWritesTablesAndSaysWhy) {
  const std::string dir = WriteRunDir(TempDir("nognuplot"), PendulumMetrics());
  ReportOptions opts;
  opts.figure.gnuplot = "/nonexistent/advshield-gnuplot";
  const RunReport r = WriteRunReport(dir, opts);
  EXPECT_TRUE(r.figures.attempted);
  EXPECT_TRUE(r.figures.figures.empty());
  const std::string report = ReadFile(dir + "/report.md");
  EXPECT_NE(report.find("Figures are absent: gnuplot is not available: cannot run `/nonexistent/advshield-gnuplot -e "
                        "'print GPVAL_TERMINALS; print GPVAL_VERSION, GPVAL_PATCHLEVEL'`: No such file or directory"),
            std::string::npos)
      << report;
  EXPECT_EQ(report.find("!["), std::string::npos);
  EXPECT_TRUE(std::filesystem::exists(dir + "/table.md"));
  EXPECT_TRUE(std::filesystem::exists(dir + "/table.csv"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/figures/c_sweep.png"));
}

TEST(ReportRun, FailingGnuplotNamesTheCommandAndItsError) {
  // A stand-in that passes the probe but fails every script, as gnuplot does on a bad script.
  const std::string bin = TempDir("fakebin");
  std::filesystem::create_directories(bin);
  const std::string fake = bin + "/fake-gnuplot";
  std::ofstream(fake) << "#!/bin/sh\n"
                         "if [ \"$1\" = -e ]; then echo 'dumb pngcairo svg' >&2; echo '5.4 4' >&2; exit 0; fi\n"
                         "echo '' >&2\necho \"\\\"$1\\\" line 3: warning: something odd\" >&2\n"
                         "echo \"\\\"$1\\\" line 7: unknown terminal\" >&2\nexit 1\n";
  ::chmod(fake.c_str(), 0755);
  const auto info = DetectGnuplot(fake);
  ASSERT_TRUE(info.available) << info.problem;
  EXPECT_EQ(info.terminal, "pngcairo");
  EXPECT_EQ(info.version, "gnuplot 5.4 patchlevel 4");
  const std::string dir = WriteRunDir(TempDir("failgnuplot"), PendulumMetrics());
  ReportOptions opts;
  opts.figure.gnuplot = fake;
  const RunReport r = WriteRunReport(dir, opts);
  ASSERT_EQ(r.figures.figures.size(), 4u);
  const Figure* f = r.figures.Find("c_sweep");
  ASSERT_NE(f, nullptr);
  EXPECT_FALSE(f->ok);
  EXPECT_NE(f->problem.find("`" + fake + " c_sweep.gp` exited with status 1: \"c_sweep.gp\" line 7: unknown terminal"),
            std::string::npos)
      << f->problem;
  const std::string report = ReadFile(dir + "/report.md");
  EXPECT_NE(report.find("*Figure \"C sweep\" is absent: `" + fake + " c_sweep.gp` exited with status 1"),
            std::string::npos)
      << report;
}

TEST(ReportRun, FallsBackToSvgWithoutPngTerminals) {
  if (!DetectGnuplot("gnuplot").available) GTEST_SKIP() << "no gnuplot";
  // The real gnuplot behind a probe that offers only svg (as a build without cairo and gd).
  const std::string bin = TempDir("fakebin_svg");
  std::filesystem::create_directories(bin);
  const std::string fake = bin + "/svg-only-gnuplot";
  std::ofstream(fake) << "#!/bin/sh\n"
                         "if [ \"$1\" = -e ]; then echo 'dumb svg' >&2; echo '5.4 4' >&2; exit 0; fi\n"
                         "exec gnuplot \"$@\"\n";
  ::chmod(fake.c_str(), 0755);
  nlohmann::json m;
  m["system"] = PendulumMetrics()["system"];
  m["performance"] = PendulumMetrics()["performance"];
  const std::string dir = WriteRunDir(TempDir("svg"), m);
  ReportOptions opts;
  opts.figure.gnuplot = fake;
  const RunReport r = WriteRunReport(dir, opts);
  EXPECT_EQ(r.figures.terminal, "svg");
  ASSERT_EQ(r.figures.figures.size(), 1u);
  ASSERT_TRUE(r.figures.figures[0].ok) << r.figures.figures[0].problem;
  EXPECT_EQ(r.figures.figures[0].file, "figures/performance.svg");
  EXPECT_NE(ReadFile(dir + "/figures/performance.svg").find("<svg"), std::string::npos);
  EXPECT_NE(ReadFile(dir + "/report.md").find("![Return, original vs shielded](figures/performance.svg)"),
            std::string::npos);
}

TEST(ReportRun, HangingGnuplotIsKilledAfterTheTimeout) {
  const std::string bin = TempDir("fakebin_hang");
  std::filesystem::create_directories(bin);
  const std::string fake = bin + "/hanging-gnuplot";
  std::ofstream(fake) << "#!/bin/sh\n"
                         "if [ \"$1\" = -e ]; then echo 'png' >&2; echo '5.4 4' >&2; exit 0; fi\n"
                         "exec sleep 30\n";
  ::chmod(fake.c_str(), 0755);
  nlohmann::json m;
  m["system"] = PendulumMetrics()["system"];
  m["performance"] = PendulumMetrics()["performance"];
  const std::string dir = WriteRunDir(TempDir("hang"), m);
  ReportOptions opts;
  opts.figure.gnuplot = fake;
  opts.figure.timeout_seconds = 0.3;
  const RunReport r = WriteRunReport(dir, opts);
  ASSERT_EQ(r.figures.figures.size(), 1u);
  EXPECT_FALSE(r.figures.figures[0].ok);
  EXPECT_NE(r.figures.figures[0].problem.find("performance.gp` did not finish within the timeout and was killed"),
            std::string::npos)
      << r.figures.figures[0].problem;
}

TEST(ReportRun, NoFiguresOption) {
  const std::string dir = WriteRunDir(TempDir("nofig"), PendulumMetrics());
  ReportOptions opts;
  opts.figures = false;
  const RunReport r = WriteRunReport(dir, opts);
  EXPECT_FALSE(r.figures.attempted);
  EXPECT_NE(ReadFile(dir + "/report.md").find("Figures were turned off (--no-figures)."), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(dir + "/figures"));
}

}  // namespace
}  // namespace advshield::report
