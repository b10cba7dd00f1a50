// `advshield run`: the whole pipeline of the paper on one victim (docs/pipeline.md), each
// stage a file in the run directory (docs/run-directory.md). A stage is skipped when its key
// — a hash of its own settings and the keys of the stages it reads — and its output files
// are unchanged (manifest.json), so a killed run resumes; the auxiliary policy's training
// also resumes from its checkpoint. Same config and seed give the same files at any thread
// count.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "advshield/pipeline/config.h"

namespace advshield {

/// The stages in execution order.
const std::vector<std::string>& PipelineStages();

struct PipelineOptions {
  bool quiet = false;      ///< No progress bars or stage lines.
  bool force = false;      ///< Rerun every stage.
  std::string stop_after;  ///< Stop after this stage (empty = run all).
  /// Test hook: std::_Exit(3) after the aux trainer wrote this many checkpoints (0 = off).
  int abort_aux_after_checkpoints = 0;
  /// Writes the report files of `dir` from its metrics.json (set by the CLI: the report module).
  std::function<void(const std::string& dir, bool figures)> write_report;
};

/// Runs (or resumes) the pipeline into `dir`. Throws InputError on bad inputs, naming the file.
void RunPipeline(const RunConfig& config, const std::string& dir, const PipelineOptions& options);

}  // namespace advshield
