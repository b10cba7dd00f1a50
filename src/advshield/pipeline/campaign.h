// `advshield campaign`: several pipelines, one after another, each into OUT_ROOT/<name>, and
// one table of their rows (docs/cluster.md "Campaigns"). Resumable, because every pipeline
// is: a rerun skips the stages that are done. Under MPI every stage of every pipeline is
// spread over the ranks (core/cluster.h).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "advshield/pipeline/pipeline.h"

namespace advshield {

/// The pipelines of a campaign, in order.
struct Campaign {
  std::vector<std::string> configs;  ///< Run config paths.
  std::string out_root = "runs";     ///< Each pipeline runs into out_root/<config name>.
};

/// Reads a campaign file: YAML with `configs:` (a list of run config paths, relative to the
/// file) and optionally `out_root:` (relative to the file). InputError names the file and key.
Campaign LoadCampaign(const std::string& path);

/// How one pipeline of a campaign ended.
struct CampaignRun {
  std::string name;    ///< The config's name.
  std::string config;  ///< Its path.
  std::string dir;     ///< Its run directory.
  bool ok = false;
  std::string error;  ///< The InputError's message when !ok.
  double wall_seconds = 0.0;
};

/// Loads and checks every config first (a bad one or two with the same name stop the
/// campaign before anything runs), then runs each pipeline (threads >= 0 overrides the
/// configs'). A pipeline that fails with bad input stops the campaign unless `keep_going`,
/// in which case it is reported and the next one runs. `on_start(i, run)` and
/// `on_finish(i, run)` (optional) are called around pipeline i.
std::vector<CampaignRun> RunCampaign(const Campaign& campaign, const PipelineOptions& options, int threads,
                                     bool keep_going,
                                     const std::function<void(size_t, const CampaignRun&)>& on_start = nullptr,
                                     const std::function<void(size_t, const CampaignRun&)>& on_finish = nullptr);

}  // namespace advshield
