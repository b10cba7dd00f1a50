#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "advshield/core/error.h"
#include "advshield/core/rng.h"
#include "advshield/core/timing.h"
#include "advshield/shield/detector.h"

namespace advshield {

std::unique_ptr<Detector> FitDetector(const DetectorDataset& data, const DetectorFitOptions& o,
                                      const std::string& data_name, DetectorMetrics* test_metrics) {
  if (o.kind != "mlp" && o.kind != "forest")
    ThrowInput("detector kind '{}' is not accepted; use mlp or forest", o.kind);
  if (!(o.test_fraction > 0.0 && o.test_fraction < 1.0)) {
    ThrowInput("detector test fraction {} must be in (0, 1)", o.test_fraction);
  }
  if (o.kind == "mlp" && !o.train_mlp) {
    ThrowInput(
        "an MLP detector needs libtorch, and this advshield was built without it (-DADVSHIELD_WITH_TORCH=OFF); "
        "use the forest detector or rebuild with -DADVSHIELD_WITH_TORCH=ON");
  }
  const Stopwatch clock;
  const auto [train, test] = SplitDataset(data, o.test_fraction, o.seed);
  for (const DetectorDataset* d : {&train, &test}) {
    if (d->UnsafeCount() == 0 || d->UnsafeCount() == d->Size()) {
      ThrowInput(
          "'{}' has {} rows, {} unsafe; a detector needs safe and unsafe rows in both the training and the "
          "held-out part",
          data_name, data.Size(), data.UnsafeCount());
    }
  }
  std::string settings = "{}";
  std::unique_ptr<Detector> det;
  const uint64_t train_seed = StreamSeed(o.seed, 1);
  if (o.kind == "mlp") {
    det = o.train_mlp(train, train_seed, settings);
  } else {
    det = FitForestDetector(train, o.forest, train_seed);
    settings = nlohmann::json(
                   {{"trees", o.forest.n_trees},
                    {"max_depth", o.forest.max_depth},
                    {"class_weight", o.forest.class_weight == forest::ClassWeight::kBalanced ? "balanced" : "none"}})
                   .dump();
  }
  const DetectorMetrics m = EvaluateDetector(*det, test, o.threshold, o.threads);
  const Vec margins = det->Margins(train.obs, o.threads);
  nlohmann::json j;
  j["kind"] = o.kind;
  j["data"] = data_name;
  j["seed"] = o.seed;
  j["test_fraction"] = o.test_fraction;
  j["rows"] = data.Size();
  j["train_size"] = train.Size();
  j["train_unsafe"] = train.UnsafeCount();
  j["test_size"] = test.Size();
  j["test_unsafe"] = test.UnsafeCount();
  j["settings"] = nlohmann::json::parse(settings);
  j["test"] = nlohmann::json::parse(DetectorMetricsJson(m));
  j["threshold"] = o.threshold;
  j["margin_range"] = {margins.minCoeff(), margins.maxCoeff()};
  j["wall_seconds"] = clock.WallSeconds();
  det->training = j;
  if (test_metrics) *test_metrics = m;
  return det;
}

}  // namespace advshield
