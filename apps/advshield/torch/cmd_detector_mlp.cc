// Attaches MLP detector training (libtorch) to `advshield detector train --kind mlp`;
// compiled into the executable only when libtorch is enabled.
#include <fmt/format.h>

#include <cstdio>

#include "advshield/detector_command.h"
#include "advshield/learn/detector_train.h"

namespace advshield::cli {
namespace {

std::unique_ptr<Detector> TrainMlp(const DetectorDataset& train, const DetectorTrainFlags& f,
                                   nlohmann::json& settings) {
  learn::DetectorTrainOptions o = f.mlp;
  o.seed = f.seed;
  if (!f.quiet) {
    o.on_setting = [](const learn::DetectorSearchPoint& p) {
      fmt::print("lr {:g} batch {}: best epoch {} of {}, validation loss {:.5f}, {:.1f} s\n", p.learning_rate,
                 p.batch_size, p.best_epoch, p.epochs_run, p.validation_loss, p.seconds);
      std::fflush(stdout);
    };
  }
  learn::DetectorTrainResult r = learn::TrainMlpDetector(train, o);
  settings = nlohmann::json::parse(learn::DetectorTrainSettingsJson(o, r));
  return std::move(r.detector);
}

const bool kRegistered = [] {
  MlpDetectorTrainerSlot() = TrainMlp;
  return true;
}();

}  // namespace
}  // namespace advshield::cli
