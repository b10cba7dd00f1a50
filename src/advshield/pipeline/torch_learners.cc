#include "advshield/pipeline/torch_learners.h"

#include <torch/version.h>

namespace advshield {

PipelineLearners TorchLearners() {
  PipelineLearners l;
  l.train_detector = [](const DetectorDataset& train, const learn::DetectorTrainOptions& options,
                        std::string& settings_json) {
    learn::DetectorTrainResult r = learn::TrainMlpDetector(train, options);
    settings_json = learn::DetectorTrainSettingsJson(options, r);
    return std::move(r.detector);
  };
  l.train = learn::Train;
  l.distill_dagger = learn::DistillDagger;
  l.libtorch_version = TORCH_VERSION;
  return l;
}

}  // namespace advshield
