// advshield detector data | train | eval: the shield's detector (docs/detector.md "CLI").
#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "advshield/attack/attack.h"
#include "advshield/core/error.h"
#include "advshield/core/parse.h"
#include "advshield/core/timing.h"
#include "advshield/shield/detector.h"
#include "cli_schema.h"
#include "cli_util.h"
#include "command.h"
#include "detector_command.h"

namespace advshield::cli {

MlpDetectorTrainer& MlpDetectorTrainerSlot() {
  static MlpDetectorTrainer trainer;
  return trainer;
}

namespace {

struct DataFlags {
  EnvFlags env;
  std::string policy;
  std::vector<std::string> attacks;
  std::string out;
  DetectorDataOptions options;
  bool no_nominal = false;
};

struct EvalFlags {
  std::string detector;
  std::string data;
  double c = 0.0;
  bool json = false;
  int threads = 1;
};

std::string Counts(const DetectorDataset& d) {
  return fmt::format("{} rows ({} safe, {} unsafe)", d.Size(), d.Size() - d.UnsafeCount(), d.UnsafeCount());
}

std::string Auc(double auc) { return std::isfinite(auc) ? fmt::format("{:.4f}", auc) : "undefined (one class only)"; }

void PrintMetrics(const DetectorMetrics& m, const std::string& what) {
  fmt::print("{}: {} rows at C = {:g}\n  accuracy {:.4f}\n  TPR {}\n  FPR {}\n  AUC {}\n", what, m.n, m.threshold,
             m.accuracy, FormatRate(m.tp, m.tp + m.fn), FormatRate(m.fp, m.fp + m.tn), Auc(m.auc));
}

int RunData(DataFlags& f) {
  const auto env = MakeEnvFromFlags(f.env);
  const EnvSpec& es = env->Spec();
  const auto policy = ResolvePolicy(f.policy, *env);
  CheckPolicyFits(*policy, es, f.policy);
  f.options.include_nominal = !f.no_nominal;
  std::vector<DetectorDataset> parts;
  for (size_t a = 0; a < f.attacks.size(); ++a) {
    const std::string& path = f.attacks[a];
    const AttackSet set = LoadAttackSet(path);
    CheckAttackSetEnv(set, path, es);
    EnvFlags sf = f.env;
    if (sf.spec == "default") sf.spec = set.spec;  // the spec the attack was scored with
    const Spec spec = MakeSpecFromFlags(sf, es);
    NominalTrajectory nominal;
    try {
      nominal = ReplayNominal(*env, *policy, spec, set);
    } catch (const InputError& e) {
      ThrowInput("attack set '{}': {}", path, e.what());
    }
    DetectorDataOptions o = f.options;
    o.seed = StreamSeed(f.options.seed, a);
    try {
      parts.push_back(BuildDetectorDataset(*env, *policy, spec, nominal, set, o));
    } catch (const InputError& e) {
      ThrowInput("attack set '{}': {}", path, e.what());
    }
    fmt::print("{} ({} attack, {} evaluations, {} unsafe): {}\n", path, set.method, set.evals.size(), set.UnsafeCount(),
               Counts(parts.back()));
  }
  const DetectorDataset data = MergeDatasets(parts);
  SaveDetectorDataset(data, f.out);
  fmt::print("wrote {}: {}\n", f.out, Counts(data));
  return 0;
}

int RunTrain(const DetectorTrainFlags& f) {
  if (f.kind != "mlp" && f.kind != "forest") ThrowInput("--kind {} is not accepted; use mlp or forest", f.kind);
  if (!(f.test_fraction > 0.0 && f.test_fraction < 1.0)) {
    ThrowInput("--test-fraction {} must be in (0, 1)", f.test_fraction);
  }
  if (f.kind == "mlp" && !MlpDetectorTrainerSlot()) {
    ThrowInput(
        "--kind mlp needs libtorch, and this advshield was built without it (-DADVSHIELD_WITH_TORCH=OFF); "
        "use --kind forest or rebuild with -DADVSHIELD_WITH_TORCH=ON");
  }
  const auto flag = FlagSpelling("");
  if (f.kind == "forest") schema::Validate(f.forest, "flags", flag);
  if (f.kind == "mlp") learn::CheckDetectorTrainOptions(f.mlp, "flags", flag);
  const DetectorDataset data = LoadDetectorDataset(f.data);
  DetectorFitOptions o;
  o.kind = f.kind;
  o.test_fraction = f.test_fraction;
  o.seed = f.seed;
  o.threads = f.threads;
  o.forest = f.forest;
  o.forest.class_weight = forest::ParseClassWeight(f.class_weight);
  o.forest.threads = f.threads;
  if (f.kind == "mlp") {
    o.train_mlp = [&f](const DetectorDataset& train, uint64_t seed, std::string& settings_json) {
      DetectorTrainFlags g = f;
      g.seed = seed;
      nlohmann::json settings;
      auto det = MlpDetectorTrainerSlot()(train, g, settings);
      settings_json = settings.dump();
      return det;
    };
  }
  DetectorMetrics held_out;
  const auto det = FitDetector(data, o, f.data, &held_out);
  const nlohmann::json& j = det->training;
  const nlohmann::json& settings = j["settings"];
  SaveDetector(*det, f.out);
  fmt::print("{}\ntrained on {} of {} rows from {} in {:.1f} s\n", det->Describe(), j["train_size"].get<int64_t>(),
             data.Size(), f.data, j["wall_seconds"].get<double>());
  if (f.kind == "mlp") {
    fmt::print("chosen: lr {} batch {} epochs {} (validation loss {:.5f})\n", settings["learning_rate"].get<double>(),
               settings["batch_size"].get<int>(), settings["epochs"].get<int>(),
               settings["validation_loss"].get<double>());
  }
  PrintMetrics(held_out, "held-out");
  fmt::print("wrote {}\n", f.out);
  return 0;
}

int RunEval(const EvalFlags& f) {
  const DetectorDataset data = LoadDetectorDataset(f.data);
  EnvSpec expect;
  expect.name = data.env;
  expect.obs_names = data.obs_names;
  const auto det = LoadDetector(f.detector, &expect);
  const DetectorMetrics m = EvaluateDetector(*det, data, f.c, f.threads);
  if (f.json) {
    fmt::print("{}", DetectorMetricsJson(m));
  } else {
    fmt::print("{}\n", det->Describe());
    PrintMetrics(m, f.data);
  }
  return 0;
}

RegisterCommand reg(
    "detector", "Detector of adversarial states: build its data, train it, evaluate it",
    [](CLI::App& app) -> std::function<int()> {
      app.require_subcommand(1);
      auto df = std::make_shared<DataFlags>();
      CLI::App* data = app.add_subcommand("data", "Label the states of attack sets into a detector dataset");
      AddEnvFlags(*data, df->env);
      data->add_option("--policy", df->policy, "The victim the attack sets were made on")->required();
      data->add_option("--attack", df->attacks, "Attack set (HDF5); repeat for several")->required();
      data->add_option("--out", df->out, "Output dataset (HDF5)")->required();
      data->add_option("--max-safe", df->options.max_safe, "Cap on safe rows per attack set (uniform subsample)")
          ->capture_default_str();
      data->add_option("--max-unsafe", df->options.max_unsafe, "Cap on unsafe rows per attack set")
          ->capture_default_str();
      data->add_flag("--no-nominal", df->no_nominal, "Do not add the nominal trajectory's states as safe rows");
      data->add_option("--seed", df->options.seed, "Subsampling seed")->capture_default_str();
      data->add_option("--threads", df->options.threads, "Worker threads for the replays (0 = all cores)")
          ->capture_default_str();

      auto tf = std::make_shared<DetectorTrainFlags>();
      CLI::App* train = app.add_subcommand("train", "Train a detector (mlp or forest) and report held-out metrics");
      train->add_option("--data", tf->data, "Detector dataset (from `advshield detector data`)")->required();
      train->add_option("--kind", tf->kind, "mlp (needs libtorch) or forest")->capture_default_str();
      train->add_option("--out", tf->out, "Output detector file")->required();
      train->add_option("--test-fraction", tf->test_fraction, "Held-out fraction of each class")->capture_default_str();
      train->add_option("--seed", tf->seed, "Seed of the split and the training")->capture_default_str();
      AddSchemaFlags(*train, tf->mlp, "", "");
      AddSchemaFlags(*train, tf->forest, "", "");
      train->add_option("--class-weight", tf->class_weight, "Forest: balanced or none")->capture_default_str();
      train->add_option("--threads", tf->threads, "Forest fitting and evaluation threads (0 = all cores)")
          ->capture_default_str();
      train->add_flag("--quiet", tf->quiet, "No progress lines");

      auto ef = std::make_shared<EvalFlags>();
      CLI::App* eval = app.add_subcommand("eval", "Confusion counts, TPR, FPR and ROC AUC of a detector on a dataset");
      eval->add_option("--detector", ef->detector, "Detector file")->required();
      eval->add_option("--data", ef->data, "Detector dataset")->required();
      eval->add_option("--c", ef->c, "Threshold C: the detector fires iff S_safe - S_unsafe <= C")
          ->capture_default_str();
      eval->add_flag("--json", ef->json, "Print the metrics as JSON");
      eval->add_option("--threads", ef->threads, "Threads (0 = all cores)")->capture_default_str();

      return [=]() -> int {
        if (data->parsed()) return RunData(*df);
        if (train->parsed()) return RunTrain(*tf);
        return RunEval(*ef);
      };
    });

}  // namespace

}  // namespace advshield::cli
