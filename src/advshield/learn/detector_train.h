// Training of MLP detectors with libtorch (docs/pipeline.md "Detector"): obs x 128 x 128 x 128
// x 2 (ReLU), cross-entropy with balanced class weights, Adam, and the paper's small
// hyper-parameter search on a validation split. The result runs through the Eigen path.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "advshield/core/error.h"
#include "advshield/core/schema.h"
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
  std::vector<int> hidden = {128, 128, 128};          ///< Hidden widths (ReLU).
  std::vector<double> learning_rates = {1e-3, 1e-4};  ///< Searched (paper: 1e-4 .. 1e-3).
  std::vector<int> batch_sizes = {64, 1024};          ///< Searched (paper: 64 .. 1024).
  int min_epochs = 5;                                 ///< Epoch range searched (paper: 5 .. 50):
  int max_epochs = 50;                                ///< the best validation epoch in it is kept.
  int patience = 5;                                   ///< Stop a setting after this many epochs without improvement.
  double validation_fraction = 0.2;                   ///< Of the training rows (stratified).
  bool balanced = true;                               ///< Class weights n / (2 n_k).
  uint64_t seed = 0;
  std::function<void(const DetectorSearchPoint&)> on_setting;  ///< Called after each setting (progress).
};

/// The schema of the MLP search (core/schema.h): the `detector.*` keys and `detector train`'s
/// flags. The seed and the progress callback are the caller's.
template <class V>
void VisitFields(V& v, DetectorTrainOptions& o) {
  v("hidden", o.hidden, "mlp: hidden widths (ReLU)", schema::NonEmptyList(schema::AtLeast(1)));
  v("learning_rates", o.learning_rates, "mlp: learning rates searched", schema::NonEmptyList(schema::Above(0)));
  v("batch_sizes", o.batch_sizes, "mlp: batch sizes searched", schema::NonEmptyList(schema::AtLeast(1)));
  v("min_epochs", o.min_epochs, "mlp: fewest epochs of a setting (its best epoch is kept)", schema::AtLeast(1));
  v("max_epochs", o.max_epochs, "mlp: most epochs of a setting (>= min_epochs)", schema::AtLeast(1));
  v("patience", o.patience, "mlp: epochs without improvement before a setting stops", schema::AtLeast(1));
  v("validation_fraction", o.validation_fraction, "mlp: validation part of the training rows",
    schema::Rule{"be in (0, 1)", [](double x) { return x > 0.0 && x < 1.0; }, {}});
  v("balanced", o.balanced, "mlp: class weights n / (2 n_k)");
}

/// The schema's rules and min_epochs <= max_epochs (InputError naming the fields as `name_of`
/// spells them).
inline void CheckDetectorTrainOptions(const DetectorTrainOptions& o, const std::string& where,
                                      const schema::NameOf& name_of = schema::AsNamed) {
  schema::Validate(o, where, name_of);
  if (o.min_epochs > o.max_epochs) {
    ThrowInput("{}: '{}' ({}) must be <= '{}' ({})", where, name_of("min_epochs"), o.min_epochs, name_of("max_epochs"),
               o.max_epochs);
  }
}

struct DetectorTrainResult {
  std::unique_ptr<Detector> detector;
  double learning_rate = 0.0;  ///< Chosen setting.
  int batch_size = 0;
  int epochs = 0;
  double validation_loss = 0.0;  ///< Balanced cross-entropy of the chosen setting.
  double wall_seconds = 0.0;
  std::vector<DetectorSearchPoint> search;  ///< Every setting, in grid order (lr-major).
};

/// The searched and chosen settings of a training run as a JSON object (Detector::training "settings").
std::string DetectorTrainSettingsJson(const DetectorTrainOptions& options, const DetectorTrainResult& result);

/// Trains on `train` with one intra-op thread; the same seed gives the same detector.
DetectorTrainResult TrainMlpDetector(const DetectorDataset& train, const DetectorTrainOptions& options);

}  // namespace advshield::learn
