// Shared by `run`, `campaign` and `report`: the pipeline options of the CLI (report hook,
// trainers) and the headline printout.
#include <fmt/format.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "advshield/core/error.h"
#include "advshield/io/files.h"
#include "advshield/report/report.h"
#include "advshield/report/table.h"
#ifdef ADVSHIELD_HAVE_TORCH
#include "advshield/pipeline/torch_learners.h"
#endif
#include "cli_util.h"

namespace advshield::cli {
namespace {

std::string RateText(const nlohmann::json& r) {
  if (!r.is_object() || !r.contains("count")) return "-";
  return fmt::format("{:.2f}% ({}/{}) [{:.2f}%, {:.2f}%]", 100.0 * r["rate"].get<double>(), r["count"].get<int64_t>(),
                     r["total"].get<int64_t>(), 100.0 * r["ci95"][0].get<double>(), 100.0 * r["ci95"][1].get<double>());
}

}  // namespace

PipelineOptions CliPipelineOptions() {
  PipelineOptions o;
  o.write_report = [](const std::string& dir, bool figures) {
    report::ReportOptions o;
    o.figures = figures;
    const report::RunReport r = report::WriteRunReport(dir, o);
    if (!r.figures.absent_reason.empty())
      fmt::print(stderr, "advshield: figures absent: {}\n", r.figures.absent_reason);
  };
#ifdef ADVSHIELD_HAVE_TORCH
  o.learners = TorchLearners();
#endif
  return o;
}

void PrintRunSummary(const std::string& dir) {
  const std::string path = (std::filesystem::path(dir) / "metrics.json").string();
  nlohmann::json m;
  try {
    m = nlohmann::json::parse(ReadFile(path));
  } catch (const nlohmann::json::exception& e) {
    ThrowInput("'{}' is not JSON ({})", path, e.what());
  }
  const auto get = [&](const char* a, const char* b) -> nlohmann::json {
    return m.contains(a) && m[a].contains(b) ? m[a][b] : nlohmann::json();
  };
  fmt::print("run {}: {} / {}\n", m["run"].value("name", "?"), get("system", "env").dump(),
             get("system", "victim").dump());
  fmt::print("  random attack      {}\n", RateText(get("attacks", "random")));
  fmt::print("  BO attack          {}\n", RateText(get("attacks", "bo")));
  fmt::print("  BO attack, shield  {}\n", RateText(get("attacks", "bo_shielded")));
  if (m.contains("ceiling")) {
    fmt::print("  ceiling            {}{}\n", m["ceiling"].value("lower_bound", false) ? ">= " : "",
               RateText(m["ceiling"]["ceiling"]));
  }
  fmt::print("  defense success    {}\n", RateText(m.value("defense", nlohmann::json())));
  if (m.contains("defense_against_ceiling")) {
    fmt::print("  defense of recov.  {}\n", RateText(m["defense_against_ceiling"]["defense_of_recoverable"]));
  }
  if (m.contains("attack_improvement")) {
    fmt::print("  attack improvement {:.2f}%\n", 100.0 * m["attack_improvement"]["value"].get<double>());
  }
  if (m.contains("performance")) {
    const auto& p = m["performance"];
    fmt::print("  return original    {} (std {})\n", p["original"]["return_mean"].dump(),
               p["original"]["return_std"].dump());
    fmt::print("  return shielded    {} (std {}), relative change {}\n", p["shielded"]["return_mean"].dump(),
               p["shielded"]["return_std"].dump(), p["relative_change"].dump());
    fmt::print("  interventions      {}\n", RateText(p["shielded"]["interventions"]));
  }
  const report::TableRow row = report::ReadTableRow(dir);
  fmt::print("\n{}\n", report::MarkdownTable(std::span<const report::TableRow>(&row, 1)));
  fmt::print("files in {} (report.md, table.md, table.csv, metrics.json)\n", dir);
}

}  // namespace advshield::cli
