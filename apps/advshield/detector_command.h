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

#include "advshield/learn/detector_train.h"
#include "advshield/shield/detector.h"

namespace advshield::cli {

/// Flags of `advshield detector train`.
struct DetectorTrainFlags {
  std::string data;              ///< Detector dataset (HDF5).
  std::string kind = "mlp";      ///< mlp | forest.
  std::string out;               ///< Detector file.
  double test_fraction = 0.2;    ///< Held-out rows (stratified).
  uint64_t seed = 0;
  // MLP.
  std::string lr = "1e-3,1e-4";  ///< Learning rates searched.
  std::string batch = "64,1024"; ///< Batch sizes searched.
  std::string epochs = "5:50";   ///< Epoch range MIN:MAX (or one number).
  std::string hidden = "128,128,128";
  int patience = learn::DetectorTrainOptions{}.patience;
  double validation_fraction = learn::DetectorTrainOptions{}.validation_fraction;
  // Forest.
  int trees = 100;
  int max_depth = 50;
  std::string class_weight = "balanced";
  int threads = 1;
  bool quiet = false;
};

/// Trains an MLP detector on `train`; fills `settings` (JSON object) with the searched and
/// chosen hyper-parameters and the training wall time.
using MlpDetectorTrainer =
    std::function<std::unique_ptr<Detector>(const DetectorDataset& train, const DetectorTrainFlags& flags,
                                            nlohmann::json& settings)>;

/// --lr as a list of positive numbers (InputError naming the flag otherwise).
std::vector<double> DetectorLearningRates(const DetectorTrainFlags& flags);
/// A comma-separated list of positive integers given to `flag` (e.g. --batch, --hidden).
std::vector<int> DetectorIntList(const std::string& text, const std::string& flag);
/// --epochs "MIN:MAX" (or "N" = N:N) with 1 <= MIN <= MAX.
std::pair<int, int> DetectorEpochRange(const std::string& text);

/// The registered MLP trainer (empty when the CLI is built without libtorch).
MlpDetectorTrainer& MlpDetectorTrainerSlot();

}  // namespace advshield::cli
