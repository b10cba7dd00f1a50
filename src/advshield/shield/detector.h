// Detectors of adversarial states (docs/pipeline.md "Defense"): a classifier over
// observations giving scores S_safe(o), S_unsafe(o) (class probabilities, each in [0, 1],
// summing to 1). A detector fires iff S_safe(o) <= S_unsafe(o) + C, i.e. iff its margin
// m(o) = S_safe(o) - S_unsafe(o) (in [-1, 1]) is <= C; C = 0 is the plain argmax rule.
// Two kinds: an MLP (trained with libtorch, learn/detector_train.h; inference is the float
// Eigen forward pass of policy/mlp_policy.h) and a random forest (forest/forest.h).
// File format: docs/detector.md.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "advshield/attack/attack.h"
#include "advshield/core/stats.h"
#include "advshield/core/types.h"
#include "advshield/forest/forest.h"
#include "advshield/policy/mlp_policy.h"

namespace advshield {

/// Labels of the detector dataset.
inline constexpr int kSafeLabel = 0;
inline constexpr int kUnsafeLabel = 1;

/// Labelled observations (method.md "Detector dataset"): states of safe rollouts are safe;
/// for an unsafe rollout the perturbed state and every later state are unsafe.
struct DetectorDataset {
  std::string env;          ///< Env registry name.
  Names obs_names;          ///< One name per observation entry.
  RowMat obs;               ///< n x ObsDim.
  std::vector<int> labels;  ///< n labels, kSafeLabel or kUnsafeLabel.
  int64_t Size() const { return static_cast<int64_t>(labels.size()); }
  int64_t UnsafeCount() const;
};

/// How BuildDetectorDataset samples the attack data.
struct DetectorDataOptions {
  int64_t max_safe = 50000;     ///< Cap on safe observations (uniform subsample beyond it).
  int64_t max_unsafe = 50000;   ///< Cap on unsafe observations (uniform subsample beyond it).
  bool include_nominal = true;  ///< Add the nominal trajectory's observations as safe.
  uint64_t seed = 0;            ///< Subsampling stream.
  int threads = 1;              ///< Replays of safe rollouts run in parallel (0 = all cores).
};

/// Builds the dataset from one attack set on `victim`: unsafe = every row of the set's
/// recorded unsafe rollouts; safe = the states visited by the safe evaluations (replayed
/// from `nominal`, which must carry the snapshots of set.nominal) plus, optionally, the
/// nominal trajectory. Deterministic for a seed at any thread count.
DetectorDataset BuildDetectorDataset(const Env& env, const Policy& victim, const Spec& spec,
                                     const NominalTrajectory& nominal, const AttackSet& set,
                                     const DetectorDataOptions& options);
/// Concatenates datasets of the same env and obs dim (InputError naming the mismatch).
DetectorDataset MergeDatasets(const std::vector<DetectorDataset>& parts);
/// Splits rows into (first, second) with `fraction` of each class in `second`, shuffled by
/// `seed` (stratified).
std::pair<DetectorDataset, DetectorDataset> SplitDataset(const DetectorDataset& data, double fraction, uint64_t seed);
/// Writes / reads a dataset (HDF5; InputError naming the file on a bad file).
void SaveDetectorDataset(const DetectorDataset& data, const std::string& path);
DetectorDataset LoadDetectorDataset(const std::string& path);

/// Held-out quality of a detector at threshold C ("positive" = unsafe = the detector fires).
struct DetectorMetrics {
  int64_t n = 0, tp = 0, fp = 0, tn = 0, fn = 0;
  double accuracy = 0.0;   ///< (tp + tn) / n.
  Rate tpr;                ///< tp / (tp + fn) with its 95% interval.
  Rate fpr;                ///< fp / (fp + tn) with its 95% interval.
  double auc = 0.0;        ///< ROC AUC of -margin (ties counted half).
  double threshold = 0.0;  ///< C.
};

/// A trained detector. Margin() is const, thread-safe and allocation-free (after the first
/// call on a thread), so one object serves every rollout worker.
class Detector {
 public:
  virtual ~Detector() = default;
  /// "mlp" or "forest".
  virtual std::string Kind() const = 0;
  virtual int ObsDim() const = 0;
  /// m(o) = S_safe(o) - S_unsafe(o) in [-1, 1] for one observation (size ObsDim()).
  virtual double Margin(std::span<const double> obs) const = 0;
  /// True iff the detector fires: m(o) <= C.
  bool Fires(std::span<const double> obs, double c) const { return Margin(obs) <= c; }
  /// Margins of every row of `obs` (n x ObsDim).
  Vec Margins(const RowMat& obs, int threads = 1) const;
  /// One line: kind, architecture, env.
  virtual std::string Describe() const = 0;

  std::string env;  ///< Env the detector was trained for.
  Names obs_names;  ///< Observation names it expects.
  nlohmann::json training =
      nlohmann::json::object();  ///< Training settings and held-out metrics (the file's training_json).
};

/// MLP detector: an MlpPolicyData with 2 outputs (logits of safe, unsafe), no squash; the
/// scores are their softmax.
std::unique_ptr<Detector> MakeMlpDetector(MlpPolicyData net);
/// Forest detector: a fitted 2-class RandomForest over observations; scores = leaf fractions.
std::unique_ptr<Detector> MakeForestDetector(forest::RandomForest forest);
/// Fits a forest detector on `train` (class weights per `options`, seeded).
std::unique_ptr<Detector> FitForestDetector(const DetectorDataset& train, const forest::ForestOptions& options,
                                            uint64_t seed);

/// Metrics of `detector` on `data` at threshold C.
DetectorMetrics EvaluateDetector(const Detector& detector, const DetectorDataset& data, double c, int threads = 1);
/// JSON object of the metrics (counts, rates with "ci95", auc, threshold).
std::string DetectorMetricsJson(const DetectorMetrics& m);

/// How FitDetector trains a detector from a dataset.
struct DetectorFitOptions {
  std::string kind = "mlp";    ///< "mlp" (needs train_mlp) or "forest".
  double test_fraction = 0.2;  ///< Held out (stratified) for the reported metrics.
  double threshold = 0.0;      ///< C of the held-out metrics (the shield's C).
  uint64_t seed = 0;           ///< Split stream; the trainers get StreamSeed(seed, 1).
  int threads = 1;
  forest::ForestOptions forest;  ///< Forest settings (kind "forest").
  /// MLP trainer (learn::TrainMlpDetector and its settings JSON, libtorch): trains on `train`
  /// with `seed` and returns the detector; `settings_json` receives a JSON object.
  std::function<std::unique_ptr<Detector>(const DetectorDataset& train, uint64_t seed, std::string& settings_json)>
      train_mlp;
};

/// Splits `data`, trains, measures the held-out part at C and records everything in the
/// detector's training metrics, Detector::training (docs/run-directory.md "detector": kind, train_size,
/// train_unsafe, test_size, test (DetectorMetricsJson), threshold, margin_range = min and max
/// margin over the training rows (the C sweep's range), settings, wall_seconds). Throws
/// InputError when a part lacks either class, naming `data_name`.
std::unique_ptr<Detector> FitDetector(const DetectorDataset& data, const DetectorFitOptions& options,
                                      const std::string& data_name, DetectorMetrics* test_metrics = nullptr);

/// Writes a detector file atomically (docs/detector.md).
void SaveDetector(const Detector& detector, const std::string& path);
/// Reads a detector file; when `expect` is given, checks env name and obs dim against it and
/// throws InputError naming the file and the mismatch.
std::unique_ptr<Detector> LoadDetector(const std::string& path, const EnvSpec* expect = nullptr);

}  // namespace advshield
