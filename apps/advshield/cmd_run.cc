// advshield run: the whole pipeline of one config into a run directory (docs/pipeline.md).
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <cstdlib>
#include <filesystem>

#include "advshield/cli_util.h"
#include "advshield/command.h"
#include "advshield/core/cluster.h"
#include "advshield/core/error.h"
#include "advshield/pipeline/pipeline.h"

namespace advshield::cli {
namespace {

struct RunFlags {
  std::string config;
  std::string out;
  bool force = false;
  bool quiet = false;
  std::string stop_after;
  int threads = -1;
  int abort_aux = 0;
};

int RunRun(const RunFlags& f) {
  RunConfig cfg = LoadRunConfig(f.config);
  if (f.threads >= 0) cfg.threads = f.threads;
  const std::string dir = f.out.empty() ? (std::filesystem::path("runs") / cfg.name).string() : f.out;
  PipelineOptions o = CliPipelineOptions();
  o.force = f.force;
  o.quiet = f.quiet;
  o.stop_after = f.stop_after;
  if (f.abort_aux > 0) {
    o.after_aux_checkpoint = [n = f.abort_aux](int written) {
      if (written >= n) std::_Exit(3);  // a kill at a known point (resume tests)
    };
  }
  RunPipeline(cfg, dir, o);
  // Rank 0 wrote the files and alone prints (core/cluster.h).
  if (cluster::IsRoot() && (f.stop_after.empty() || f.stop_after == "report")) PrintRunSummary(dir);
  return 0;
}

RegisterCommand reg("run",
                    "Run the whole pipeline (attacks, detector, aux policy, shield, evaluation, report) of a config",
                    [](CLI::App& app) -> std::function<int()> {
                      auto f = std::make_shared<RunFlags>();
                      app.add_option("config", f->config, "Run configuration (YAML, docs/pipeline.md)")->required();
                      app.add_option("--out", f->out, "Run directory (default: runs/<name>)");
                      app.add_flag("--force", f->force, "Rerun every stage even if its inputs are unchanged");
                      app.add_option("--stop-after", f->stop_after,
                                     fmt::format("Stop after this stage ({})", fmt::join(PipelineStages(), ", ")));
                      app.add_option("--threads", f->threads,
                                     "Worker threads (overrides the config; results do not depend on it)");
                      app.add_flag("--quiet", f->quiet, "No progress output");
                      app.add_option("--abort-aux-after-checkpoints", f->abort_aux,
                                     "Testing: exit(3) after this many aux checkpoints")
                          ->group("");
                      return [f] { return RunRun(*f); };
                    });

}  // namespace
}  // namespace advshield::cli
