// Attaches MLP detector training (libtorch) to `advshield detector train --kind mlp`;
// compiled into the executable only when libtorch is enabled.
#include "advshield/detector_command.h"
#include "advshield/learn/detector_train.h"

namespace advshield::cli {
namespace {

std::unique_ptr<Detector> TrainMlp(const DetectorDataset& train, const DetectorTrainFlags& f,
                                   nlohmann::json& settings) {
  learn::DetectorTrainOptions o;
  o.learning_rates = DetectorLearningRates(f);
  o.batch_sizes = DetectorIntList(f.batch, "--batch");
  o.hidden = DetectorIntList(f.hidden, "--hidden");
  std::tie(o.min_epochs, o.max_epochs) = DetectorEpochRange(f.epochs);
  o.patience = f.patience;
  o.validation_fraction = f.validation_fraction;
  o.seed = f.seed;
  learn::DetectorTrainResult r = learn::TrainMlpDetector(train, o);
  settings = {{"hidden", o.hidden},
              {"learning_rates", o.learning_rates},
              {"batch_sizes", o.batch_sizes},
              {"epochs", r.epochs},
              {"min_epochs", o.min_epochs},
              {"max_epochs", o.max_epochs},
              {"patience", o.patience},
              {"validation_fraction", o.validation_fraction},
              {"balanced", o.balanced},
              {"learning_rate", r.learning_rate},
              {"batch_size", r.batch_size},
              {"validation_loss", r.validation_loss},
              {"training_seconds", r.wall_seconds}};
  return std::move(r.detector);
}

const bool kRegistered = [] {
  MlpDetectorTrainerSlot() = TrainMlp;
  return true;
}();

}  // namespace
}  // namespace advshield::cli
