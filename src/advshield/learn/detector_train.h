// Training of MLP detectors with libtorch (docs/pipeline.md "Detector"): obs x 128 x 128 x 128
// x 2 (ReLU), cross-entropy with balanced class weights, Adam, and the paper's small
// hyper-parameter search on a validation split. The result runs through the Eigen path.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "advshield/shield/detector.h"

namespace advshield::learn {

/// Outcome of one (learning rate, batch size) setting of the search.
struct DetectorSearchPoint {
  double learning_rate = 0.0;
  int batch_size = 0;
  int best_epoch = 0;            ///< Epoch (in [min_epochs, max_epochs]) with the lowest validation loss.
  int epochs_run = 0;            ///< Epochs trained before the early stop (or max_epochs).
  double validation_loss = 0.0;  ///< Balanced cross-entropy at best_epoch.
  double seconds = 0.0;          ///< Wall time of this setting.
};

/// The MLP detector search. Its defaults are the only ones: the pipeline's `detector.*` keys
/// and `advshield detector train` start from them.
struct DetectorTrainOptions {
  std::vector<int> hidden = {128, 128, 128};           ///< Hidden widths (ReLU).
  std::vector<double> learning_rates = {1e-3, 1e-4};   ///< Searched (paper: 1e-4 .. 1e-3).
  std::vector<int> batch_sizes = {64, 1024};           ///< Searched (paper: 64 .. 1024).
  int min_epochs = 5;                                  ///< Epoch range searched (paper: 5 .. 50):
  int max_epochs = 50;                                 ///< the best validation epoch in it is kept.
  int patience = 5;                                    ///< Stop a setting after this many epochs without improvement.
  double validation_fraction = 0.2;                    ///< Of the training rows (stratified).
  bool balanced = true;                                ///< Class weights n / (2 n_k).
  uint64_t seed = 0;
  std::function<void(const DetectorSearchPoint&)> on_setting;  ///< Called after each setting (progress).
};

struct DetectorTrainResult {
  std::unique_ptr<Detector> detector;
  double learning_rate = 0.0;    ///< Chosen setting.
  int batch_size = 0;
  int epochs = 0;
  double validation_loss = 0.0;  ///< Balanced cross-entropy of the chosen setting.
  double wall_seconds = 0.0;
  std::vector<DetectorSearchPoint> search;  ///< Every setting, in grid order (lr-major).
};

/// The searched and chosen settings of a training run as a JSON object (training_json "settings").
std::string DetectorTrainSettingsJson(const DetectorTrainOptions& options, const DetectorTrainResult& result);

/// Trains on `train` with one intra-op thread; the same seed gives the same detector.
DetectorTrainResult TrainMlpDetector(const DetectorDataset& train, const DetectorTrainOptions& options);

}  // namespace advshield::learn
