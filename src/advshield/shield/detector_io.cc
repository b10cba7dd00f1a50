// The detector file (HDF5), one versioned format for both kinds; layout in docs/detector.md
// "File format".
#include <nlohmann/json.hpp>

#include "advshield/core/error.h"
#include "advshield/envs/env.h"
#include "advshield/io/hdf5.h"
#include "advshield/shield/detector.h"
#include "advshield/shield/detector_internal.h"

namespace advshield {
namespace {

constexpr const char* kFormat = "advshield.detector";
constexpr int64_t kVersion = 1;

using RowMatF = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

void WriteMlp(const h5::Node& g, const MlpPolicyData& d) {
  const uint64_t n = static_cast<uint64_t>(d.ObsDim());
  g.SetAttr("num_layers", static_cast<int64_t>(d.weights.size()));
  std::vector<std::string> acts;
  for (Activation a : d.activations) acts.push_back(ActivationName(a));
  g.SetAttr("activations", nlohmann::json(acts).dump());
  g.SetAttr("normalize_obs", static_cast<int64_t>(d.normalize_obs ? 1 : 0));
  g.SetAttr("obs_epsilon", d.obs_epsilon);
  g.SetAttr("obs_clip", d.obs_clip);
  const Vec mean = d.normalize_obs ? d.obs_mean : Vec::Zero(static_cast<Eigen::Index>(n));
  const Vec var = d.normalize_obs ? d.obs_var : Vec::Ones(static_cast<Eigen::Index>(n));
  g.Write("obs_mean", std::vector<double>(mean.data(), mean.data() + n), {n});
  g.Write("obs_var", std::vector<double>(var.data(), var.data() + n), {n});
  const h5::Node layers = g.CreateGroup("layers");
  for (size_t k = 0; k < d.weights.size(); ++k) {
    const h5::Node l = layers.CreateGroup(std::to_string(k));
    // float32 weights stored as float64 (exact), row-major out x in.
    const RowMatF w = d.weights[k];
    l.Write("weight", std::vector<double>(w.data(), w.data() + w.size()),
            {static_cast<uint64_t>(w.rows()), static_cast<uint64_t>(w.cols())});
    l.Write("bias", std::vector<double>(d.biases[k].data(), d.biases[k].data() + d.biases[k].size()),
            {static_cast<uint64_t>(d.biases[k].size())});
  }
}

MlpPolicyData ReadMlp(const h5::Node& g, const std::string& path) {
  MlpPolicyData d;
  const int64_t num_layers = g.GetInt("num_layers");
  if (num_layers < 1 || num_layers > 1000)
    ThrowInput("detector file '{}': num_layers {} must be in 1..1000", path, num_layers);
  std::vector<std::string> acts;
  try {
    acts = nlohmann::json::parse(g.GetString("activations")).get<std::vector<std::string>>();
  } catch (const nlohmann::json::exception&) {
    ThrowInput("detector file '{}': attribute mlp/activations is not a JSON list of names", path);
  }
  if (static_cast<int64_t>(acts.size()) != num_layers) {
    ThrowInput("detector file '{}': {} activations for {} layers", path, acts.size(), num_layers);
  }
  for (const auto& a : acts) d.activations.push_back(ParseActivation(a, "detector file '" + path + "'"));
  d.normalize_obs = g.GetInt("normalize_obs") != 0;
  d.obs_epsilon = g.GetDouble("obs_epsilon");
  d.obs_clip = g.GetDouble("obs_clip");
  const auto mean = g.ReadDoubles("obs_mean");
  const auto var = g.ReadDoubles("obs_var");
  d.obs_mean = Eigen::Map<const Vec>(mean.data(), static_cast<Eigen::Index>(mean.size()));
  d.obs_var = Eigen::Map<const Vec>(var.data(), static_cast<Eigen::Index>(var.size()));
  d.squash = OutputSquash::kNone;
  const h5::Node layers = g.OpenGroup("layers");
  for (int64_t k = 0; k < num_layers; ++k) {
    const h5::Node l = layers.OpenGroup(std::to_string(k));
    std::vector<uint64_t> dims;
    const auto w = l.ReadDoubles("weight", &dims);
    if (dims.size() != 2) ThrowInput("detector file '{}': mlp/layers/{}/weight is not 2-D", path, k);
    const RowMatF wf =
        Eigen::Map<const RowMat>(w.data(), static_cast<Eigen::Index>(dims[0]), static_cast<Eigen::Index>(dims[1]))
            .cast<float>();
    d.weights.push_back(wf);
    const auto b = l.ReadDoubles("bias");
    d.biases.push_back(Eigen::Map<const Vec>(b.data(), static_cast<Eigen::Index>(b.size())).cast<float>());
  }
  return d;
}

}  // namespace

void SaveDetector(const Detector& detector, const std::string& path) {
  if (static_cast<int>(detector.obs_names.size()) != detector.ObsDim()) {
    ThrowInput("cannot save detector to '{}': it has {} observation names for {} inputs", path,
               detector.obs_names.size(), detector.ObsDim());
  }
  const nlohmann::json& training = detector.training;
  if (!training.is_object()) {
    ThrowInput("cannot save detector to '{}': its training metrics are {}, not a JSON object", path, training.dump());
  }
  h5::WriteFileAtomic(path, [&](const h5::Node& f) {
    f.SetAttr("format", std::string(kFormat));
    f.SetAttr("version", kVersion);
    f.SetAttr("kind", detector.Kind());
    f.SetAttr("env", detector.env);
    f.SetAttr("obs_names", nlohmann::json(detector.obs_names).dump());
    f.SetAttr("obs_dim", static_cast<int64_t>(detector.ObsDim()));
    f.SetAttr("training_json", training.dump());
    if (const MlpPolicyData* d = detail::MlpDetectorData(detector)) {
      WriteMlp(f.CreateGroup("mlp"), *d);
    } else if (const forest::RandomForest* rf = detail::ForestDetectorForest(detector)) {
      rf->WriteTo(f.CreateGroup("forest"));
    } else {
      ThrowInput("cannot save detector to '{}': kind '{}' has no file format", path, detector.Kind());
    }
  });
}

std::unique_ptr<Detector> LoadDetector(const std::string& path, const EnvSpec* expect) {
  const h5::Node f = h5::OpenFile(path);
  if (!f.HasAttr("format") || f.GetString("format") != kFormat) {
    ThrowInput(
        "'{}' is not an advshield detector file (attribute format != {}); train one with `advshield detector "
        "train`",
        path, kFormat);
  }
  const int64_t version = f.GetInt("version");
  if (version != kVersion)
    ThrowInput("detector file '{}' has version {}; this build reads version {}", path, version, kVersion);
  const std::string kind = f.GetString("kind");
  const std::string env = f.GetString("env");
  const int64_t obs_dim = f.GetInt("obs_dim");
  if (expect != nullptr) {
    if (env != expect->name) {
      ThrowInput("detector file '{}' was trained for env '{}' but is used with env '{}'; train a detector for '{}'",
                 path, env, expect->name, expect->name);
    }
    if (obs_dim != expect->ObsDim()) {
      ThrowInput("detector file '{}' takes {} observation entries but env '{}' has {}", path, obs_dim, expect->name,
                 expect->ObsDim());
    }
  }
  Names obs_names;
  nlohmann::json training;
  try {
    obs_names = nlohmann::json::parse(f.GetString("obs_names")).get<Names>();
    training = nlohmann::json::parse(f.GetString("training_json"));
  } catch (const nlohmann::json::exception&) {
    ThrowInput("detector file '{}': attribute obs_names or training_json is not valid JSON", path);
  }
  std::unique_ptr<Detector> det;
  try {
    if (kind == "mlp") {
      det = MakeMlpDetector(ReadMlp(f.OpenGroup("mlp"), path));
    } else if (kind == "forest") {
      det = MakeForestDetector(forest::RandomForest::ReadFrom(f.OpenGroup("forest")));
    } else {
      ThrowInput("kind '{}' is unknown (this build reads mlp and forest)", kind);
    }
  } catch (const InputError& e) {
    const std::string what = e.what();
    if (what.find(path) != std::string::npos) throw;
    ThrowInput("detector file '{}': {}", path, what);
  }
  if (det->ObsDim() != obs_dim || static_cast<int64_t>(obs_names.size()) != obs_dim) {
    ThrowInput("detector file '{}' is inconsistent: obs_dim {}, {} obs names, network/forest takes {}", path, obs_dim,
               obs_names.size(), det->ObsDim());
  }
  det->env = env;
  det->obs_names = std::move(obs_names);
  det->training = std::move(training);
  return det;
}

}  // namespace advshield
