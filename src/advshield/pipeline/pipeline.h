// `advshield run`: the whole pipeline of the paper on one victim (docs/pipeline.md), each
// stage a file in the run directory (docs/run-directory.md). A stage is skipped when its key
// — a hash of its own settings and the keys of the stages it reads — and its output files
// are unchanged (manifest.json), so a killed run resumes; the auxiliary policy's training
// also resumes from its checkpoint. Same config and seed give the same files at any thread
// count.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "advshield/learn/detector_train.h"
#include "advshield/learn/imitation.h"
#include "advshield/learn/train.h"
#include "advshield/pipeline/config.h"
#include "advshield/shield/detector.h"

namespace advshield {

/// The libtorch trainers the pipeline calls: an MLP detector (`detector.kind: mlp`), an RL
/// fallback (`aux.algo` an RL algorithm) and a DAgger student (`aux.algo: dagger`).
/// `TorchLearners()` (pipeline/torch_learners.h, libtorch builds) fills them. A build without
/// libtorch leaves them empty; a config that needs one then fails before its first stage,
/// naming the key, and forest detectors with given fallbacks (`aux.policy`) run as usual.
struct PipelineLearners {
  /// Trains an MLP detector on `train` (options.seed set); `settings_json` receives the search.
  std::function<std::unique_ptr<Detector>(const DetectorDataset& train, const learn::DetectorTrainOptions& options,
                                          std::string& settings_json)>
      train_detector;
  /// learn::Train.
  std::function<learn::TrainResult(const Env&, const learn::HyperParams&, const learn::TrainOptions&)> train;
  /// learn::DistillDagger.
  std::function<learn::TrainResult(const Env&, const learn::HyperParams&, const learn::TrainOptions&,
                                   const learn::DaggerOptions&)>
      distill_dagger;
  std::string libtorch_version;  ///< Recorded in the manifest; empty when there is no libtorch.
};

/// The stages in execution order.
const std::vector<std::string>& PipelineStages();

struct PipelineOptions {
  bool quiet = false;      ///< No progress bars or stage lines.
  bool force = false;      ///< Rerun every stage.
  std::string stop_after;  ///< Stop after this stage (empty = run all).
  /// Called after each checkpoint of the aux trainer, with the number written (TrainOptions::
  /// after_checkpoint; the CLI's --abort-aux-after-checkpoints exits there, for resume tests).
  std::function<void(int checkpoints)> after_aux_checkpoint;
  /// Writes the report files of `dir` from its metrics.json (set by the CLI: the report module).
  std::function<void(const std::string& dir, bool figures)> write_report;
  PipelineLearners learners;  ///< Empty without libtorch (see PipelineLearners).
};

/// Throws InputError when `config` needs a trainer that `learners` lacks (a build without
/// libtorch), naming the key and the alternatives.
void CheckLearnersFor(const RunConfig& config, const PipelineLearners& learners, const std::string& where);

/// Runs (or resumes) the pipeline into `dir`. Throws InputError on bad inputs, naming the file.
void RunPipeline(const RunConfig& config, const std::string& dir, const PipelineOptions& options);

}  // namespace advshield
