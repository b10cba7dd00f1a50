// The ".policy" file format (HDF5), documented in docs/policy-format.md.
#include <fmt/format.h>

#include <Eigen/Core>
#include <filesystem>
#include <sstream>

#include "advshield/core/error.h"
#include "advshield/envs/env.h"
#include "advshield/io/hdf5.h"
#include "advshield/policy/mlp_policy.h"

namespace advshield {
namespace {

constexpr const char* kFormatName = "advshield-policy";

using RowMatF = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

std::vector<std::string> SplitComma(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(item);
  return out;
}

void WriteVec(const h5::Node& node, const std::string& name, const Vec& v) {
  node.Write(name, std::vector<double>(v.data(), v.data() + v.size()), {static_cast<uint64_t>(v.size())});
}

Vec ReadVec(const h5::Node& node, const std::string& name, const std::string& path) {
  std::vector<uint64_t> dims;
  const std::vector<double> d = node.ReadDoubles(name, &dims);
  if (dims.size() != 1) ThrowInput("policy file '{}': dataset '{}' has rank {}, expected 1", path, name, dims.size());
  return Eigen::Map<const Vec>(d.data(), static_cast<Eigen::Index>(d.size()));
}

}  // namespace

void SaveMlpPolicy(const std::string& path, const MlpPolicyData& data) {
  data.Validate("policy for '" + path + "'");
  h5::WriteFileAtomic(path, [&](const h5::Node& f) {
    f.SetAttr("format", std::string(kFormatName));
    f.SetAttr("format_version", static_cast<int64_t>(kPolicyFormatVersion));
    f.SetAttr("env", data.env);
    f.SetAttr("algorithm", data.algorithm);
    f.SetAttr("seed", static_cast<int64_t>(data.seed));
    f.SetAttr("training_steps", data.training_steps);
    f.SetAttr("obs_dim", static_cast<int64_t>(data.ObsDim()));
    f.SetAttr("action_dim", static_cast<int64_t>(data.ActionDim()));
    f.SetAttr("num_layers", static_cast<int64_t>(data.weights.size()));
    std::string acts;
    for (size_t k = 0; k < data.activations.size(); ++k) {
      if (k > 0) acts.push_back(',');
      acts.append(ActivationName(data.activations[k]));
    }
    f.SetAttr("activations", acts);
    f.SetAttr("output_squash", std::string(OutputSquashName(data.squash)));
    f.SetAttr("normalize_obs", static_cast<int64_t>(data.normalize_obs ? 1 : 0));
    f.SetAttr("obs_epsilon", data.obs_epsilon);
    f.SetAttr("obs_clip", data.obs_clip);
    const int n = data.ObsDim(), m = data.ActionDim();
    WriteVec(f, "obs_mean", data.normalize_obs ? data.obs_mean : Vec::Zero(n));
    WriteVec(f, "obs_var", data.normalize_obs ? data.obs_var : Vec::Ones(n));
    const bool scaled = data.squash != OutputSquash::kNone;
    WriteVec(f, "action_low", scaled ? data.action_low : Vec::Constant(m, -1.0));
    WriteVec(f, "action_high", scaled ? data.action_high : Vec::Constant(m, 1.0));
    const h5::Node layers = f.CreateGroup("layers");
    for (size_t k = 0; k < data.weights.size(); ++k) {
      const h5::Node g = layers.CreateGroup(std::to_string(k));
      const RowMatF W = data.weights[k];
      g.Write("weight", std::vector<float>(W.data(), W.data() + W.size()),
              {static_cast<uint64_t>(W.rows()), static_cast<uint64_t>(W.cols())});
      const VecF& b = data.biases[k];
      g.Write("bias", std::vector<float>(b.data(), b.data() + b.size()), {static_cast<uint64_t>(b.size())});
    }
  });
}

MlpPolicyData ReadMlpPolicy(const std::string& path) {
  if (!std::filesystem::exists(path)) ThrowInput("policy file '{}' does not exist", path);
  h5::Node f;
  try {
    f = h5::OpenFile(path);
  } catch (const InputError&) {
    ThrowInput("policy file '{}' is not an HDF5 file that opens (docs/policy-format.md)", path);
  }
  const auto fail = [&](const std::string& what) { ThrowInput("policy file '{}': {}", path, what); };
  if (!f.HasAttr("format")) fail("missing attribute 'format' (not an advshield policy file?)");
  const std::string format = f.GetString("format");
  if (format != kFormatName) fail("attribute format is '" + format + "', expected '" + kFormatName + "'");
  const int64_t version = f.GetInt("format_version");
  if (version < 1 || version > kPolicyFormatVersion) {
    fail("format_version " + std::to_string(version) + " is not supported (this build reads 1.." +
         std::to_string(kPolicyFormatVersion) + ")");
  }
  MlpPolicyData d;
  d.env = f.GetString("env");
  d.algorithm = f.GetString("algorithm");
  d.seed = static_cast<uint64_t>(f.GetInt("seed"));
  d.training_steps = f.GetInt("training_steps");
  const int64_t num_layers = f.GetInt("num_layers");
  if (num_layers < 1 || num_layers > 1000) fail("num_layers " + std::to_string(num_layers) + " must be in 1..1000");
  const auto acts = SplitComma(f.GetString("activations"));
  if (static_cast<int64_t>(acts.size()) != num_layers) {
    fail("'activations' lists " + std::to_string(acts.size()) + " entries but num_layers is " +
         std::to_string(num_layers));
  }
  for (const auto& a : acts) d.activations.push_back(ParseActivation(a, "policy file '" + path + "'"));
  d.squash = ParseOutputSquash(f.GetString("output_squash"), "policy file '" + path + "'");
  d.normalize_obs = f.GetInt("normalize_obs") != 0;
  d.obs_epsilon = f.GetDouble("obs_epsilon");
  d.obs_clip = f.GetDouble("obs_clip");
  d.obs_mean = ReadVec(f, "obs_mean", path);
  d.obs_var = ReadVec(f, "obs_var", path);
  d.action_low = ReadVec(f, "action_low", path);
  d.action_high = ReadVec(f, "action_high", path);
  const h5::Node layers = f.OpenGroup("layers");
  for (int64_t k = 0; k < num_layers; ++k) {
    const h5::Node g = layers.OpenGroup(std::to_string(k));
    std::vector<uint64_t> dims;
    const std::vector<float> w = g.ReadFloats("weight", &dims);
    if (dims.size() != 2) fail(fmt::format("dataset 'layers/{}/weight' has rank {}, expected 2", k, dims.size()));
    d.weights.push_back(
        Eigen::Map<const RowMatF>(w.data(), static_cast<Eigen::Index>(dims[0]), static_cast<Eigen::Index>(dims[1])));
    const std::vector<float> b = g.ReadFloats("bias", &dims);
    if (dims.size() != 1) fail(fmt::format("dataset 'layers/{}/bias' has rank {}, expected 1", k, dims.size()));
    d.biases.push_back(Eigen::Map<const VecF>(b.data(), static_cast<Eigen::Index>(b.size())));
  }
  const int64_t obs_dim = f.GetInt("obs_dim"), action_dim = f.GetInt("action_dim");
  d.Validate("policy file '" + path + "'");
  if (obs_dim != d.ObsDim() || action_dim != d.ActionDim()) {
    fail("attributes say obs_dim " + std::to_string(obs_dim) + ", action_dim " + std::to_string(action_dim) +
         " but the network is " + std::to_string(d.ObsDim()) + " -> " + std::to_string(d.ActionDim()));
  }
  return d;
}

std::unique_ptr<MlpPolicy> LoadMlpPolicy(const std::string& path, const Env& env) {
  MlpPolicyData d = ReadMlpPolicy(path);
  const EnvSpec& s = env.Spec();
  if (!d.env.empty() && d.env != s.name) {
    ThrowInput("policy file '{}' was trained on env '{}' but is being used with env '{}'; pass --env {}", path, d.env,
               s.name, d.env);
  }
  if (d.ObsDim() != s.ObsDim()) {
    ThrowInput("policy file '{}' takes {} observations but env '{}' has {}", path, d.ObsDim(), s.name, s.ObsDim());
  }
  if (d.ActionDim() != s.ActionDim()) {
    ThrowInput("policy file '{}' outputs {} actions but env '{}' has {}", path, d.ActionDim(), s.name, s.ActionDim());
  }
  return std::make_unique<MlpPolicy>(std::move(d));
}

}  // namespace advshield
