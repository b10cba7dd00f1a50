// The `advshield detector` command's training hook: `detector data`, `detector eval` and
// forest training live in cmd_detector.cc (no libtorch); MLP training needs libtorch and is
// attached by torch/cmd_detector_mlp.cc when the CLI is built with it.
#pragma once

#include <nlohmann/json.hpp>

#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "advshield/forest/forest.h"
#include "advshield/learn/detector_train.h"
#include "advshield/shield/detector.h"

namespace advshield::cli {

/// Flags of `advshield detector train`.
struct DetectorTrainFlags {
  std::string data;            ///< Detector dataset (HDF5).
  std::string kind = "mlp";    ///< mlp | forest.
  std::string out;             ///< Detector file.
  double test_fraction = 0.2;  ///< Held-out rows (stratified).
  uint64_t seed = 0;
  learn::DetectorTrainOptions mlp;  ///< MLP search (its schema's flags; seed = --seed).
  forest::ForestOptions forest;     ///< Forest (its schema's flags).
  std::string class_weight = "balanced";
  int threads = 1;
  bool quiet = false;
};

/// Trains an MLP detector on `train`; fills `settings` (JSON object) with the searched and
/// chosen hyper-parameters and the training wall time.
using MlpDetectorTrainer = std::function<std::unique_ptr<Detector>(
    const DetectorDataset& train, const DetectorTrainFlags& flags, nlohmann::json& settings)>;

/// The registered MLP trainer (empty when the CLI is built without libtorch).
MlpDetectorTrainer& MlpDetectorTrainerSlot();

}  // namespace advshield::cli
