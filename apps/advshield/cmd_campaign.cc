// advshield campaign: several pipelines into OUT_ROOT/<name> and one table of their rows
// (docs/cluster.md "Campaigns").
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <iostream>

#include "advshield/cli_util.h"
#include "advshield/command.h"
#include "advshield/core/cluster.h"
#include "advshield/core/error.h"
#include "advshield/io/files.h"
#include "advshield/pipeline/campaign.h"
#include "advshield/report/report.h"
#include "advshield/report/table.h"

namespace advshield::cli {
namespace {

struct CampaignFlags {
  std::vector<std::string> configs;
  std::string file;
  std::string out_root;
  std::string table;
  int threads = -1;
  bool force = false;
  bool quiet = false;
  bool keep_going = false;
};

int RunCampaignCommand(const CampaignFlags& f) {
  if (f.configs.empty() == f.file.empty()) {
    ThrowInput("give the run configs (CONFIG.yaml ...) or --file CAMPAIGN.yaml, not both and not neither");
  }
  Campaign campaign;
  if (!f.file.empty()) {
    campaign = LoadCampaign(f.file);
  } else {
    campaign.configs = f.configs;
  }
  if (!f.out_root.empty()) campaign.out_root = f.out_root;
  const std::string table_dir =
      f.table.empty() ? (std::filesystem::path(campaign.out_root) / "campaign").string() : f.table;
  PipelineOptions o = CliPipelineOptions();
  o.force = f.force;
  o.quiet = f.quiet;
  const size_t n = campaign.configs.size();
  const auto runs = RunCampaign(
      campaign, o, f.threads, f.keep_going,
      [&](size_t i, const CampaignRun& r) {
        if (!f.quiet) fmt::print("== campaign [{}/{}] {} -> {}\n", i + 1, n, r.name, r.dir);
        std::fflush(stdout);
      },
      [&](size_t i, const CampaignRun& r) {
        if (!r.ok) fmt::print(stderr, "campaign [{}/{}] {} failed: {}\n", i + 1, n, r.name, r.error);
      });
  std::vector<std::string> done;
  nlohmann::json j;
  j["out_root"] = campaign.out_root;
  j["runs"] = nlohmann::json::array();
  for (const CampaignRun& r : runs) {
    if (r.ok) done.push_back(r.dir);
    j["runs"].push_back({{"name", r.name},
                         {"config", r.config},
                         {"dir", r.dir},
                         {"ok", r.ok},
                         {"error", r.error},
                         {"wall_seconds", r.wall_seconds}});
  }
  EnsureWritableDirectory(table_dir);
  const size_t failed = runs.size() - done.size();
  if (!cluster::IsRoot()) return failed > 0 ? 2 : 0;  // rank 0 reads the runs' files and writes the table
  WriteFileAtomic((std::filesystem::path(table_dir) / "campaign.json").string(), j.dump(2) + "\n");
  if (!done.empty()) {
    const auto rows = report::CompareRuns(done);
    std::cout << report::MarkdownTable(rows);
    for (const auto& p : report::WriteTables(table_dir, rows)) fmt::print(stderr, "wrote {}\n", p);
  }
  if (failed > 0) {
    fmt::print(stderr, "advshield: error: {} of {} pipelines failed (see above); fix them and rerun the campaign\n",
               failed, runs.size());
    return 2;
  }
  return 0;
}

RegisterCommand reg("campaign", "Run several pipelines (a Table 1) into OUT_ROOT/<name> and write one table",
                    [](CLI::App& app) -> std::function<int()> {
                      auto f = std::make_shared<CampaignFlags>();
                      app.add_option("configs", f->configs, "Run configurations (YAML, docs/pipeline.md)");
                      app.add_option("--file", f->file,
                                     "Campaign file: YAML with configs: [paths] and out_root: DIR (docs/cluster.md)");
                      app.add_option("--out-root", f->out_root, "Where the run directories go (default: runs)");
                      app.add_option("--table", f->table,
                                     "Where table.md, table.csv and campaign.json go (default: OUT_ROOT/campaign)");
                      app.add_option("--threads", f->threads,
                                     "Worker threads (overrides the configs; results do not depend on it)");
                      app.add_flag("--force", f->force, "Rerun every stage of every pipeline");
                      app.add_flag("--keep-going", f->keep_going,
                                   "Run the other pipelines when one fails with bad input (exit code 2 at the end)");
                      app.add_flag("--quiet", f->quiet, "No progress output");
                      return [f] { return RunCampaignCommand(*f); };
                    });

}  // namespace
}  // namespace advshield::cli
