// The ".policy" file format (HDF5), documented in docs/policy-format.md.
#include <hdf5.h>

#include <Eigen/Core>
#include <cstring>
#include <filesystem>
#include <sstream>

#include "advshield/core/error.h"
#include "advshield/envs/env.h"
#include "advshield/io/hdf5.h"
#include "advshield/policy/mlp_policy.h"

namespace advshield {
namespace {

constexpr const char* kFormatName = "advshield-policy";

/// Closes an HDF5 handle on scope exit.
class H5Handle {
 public:
  H5Handle(hid_t id, herr_t (*closer)(hid_t)) : id_(id), closer_(closer) {}
  ~H5Handle() {
    if (id_ >= 0) closer_(id_);
  }
  H5Handle(const H5Handle&) = delete;
  H5Handle& operator=(const H5Handle&) = delete;
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }

 private:
  hid_t id_;
  herr_t (*closer_)(hid_t);
};

/// Silences HDF5's automatic error printing while alive (we report errors ourselves).
class QuietH5 {
 public:
  QuietH5() {
    H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietH5() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
};

// ---- writing --------------------------------------------------------------------------

struct Writer {
  std::string path;
  void Check(herr_t status, const std::string& what) const {
    if (status < 0) ThrowInput("cannot write policy file '{}': HDF5 failed writing {}", path, what);
  }
  void AttrString(hid_t loc, const std::string& name, const std::string& value) const {
    H5Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
    Check(H5Tset_size(type.get(), std::max<size_t>(value.size(), 1)), name);
    Check(H5Tset_strpad(type.get(), H5T_STR_NULLPAD), name);
    H5Handle space(H5Screate(H5S_SCALAR), H5Sclose);
    H5Handle attr(H5Acreate2(loc, name.c_str(), type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    if (!attr.ok()) Check(-1, name);
    std::string padded = value.empty() ? std::string(1, '\0') : value;
    Check(H5Awrite(attr.get(), type.get(), padded.data()), name);
  }
  void AttrInt(hid_t loc, const std::string& name, int64_t value) const {
    H5Handle space(H5Screate(H5S_SCALAR), H5Sclose);
    H5Handle attr(H5Acreate2(loc, name.c_str(), H5T_STD_I64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    if (!attr.ok()) Check(-1, name);
    Check(H5Awrite(attr.get(), H5T_NATIVE_INT64, &value), name);
  }
  void AttrDouble(hid_t loc, const std::string& name, double value) const {
    H5Handle space(H5Screate(H5S_SCALAR), H5Sclose);
    H5Handle attr(H5Acreate2(loc, name.c_str(), H5T_IEEE_F64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    if (!attr.ok()) Check(-1, name);
    Check(H5Awrite(attr.get(), H5T_NATIVE_DOUBLE, &value), name);
  }
  /// Row-major (C order) dataset of rank 1 or 2.
  void Dataset(hid_t loc, const std::string& name, hid_t file_type, hid_t mem_type, const void* data,
               std::vector<hsize_t> dims) const {
    H5Handle space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
    // No modification times in the object headers: the same policy gives the same bytes.
    H5Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose);
    H5Pset_obj_track_times(dcpl.get(), false);
    H5Handle ds(H5Dcreate2(loc, name.c_str(), file_type, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT), H5Dclose);
    if (!ds.ok()) Check(-1, name);
    Check(H5Dwrite(ds.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), name);
  }
  void VecDouble(hid_t loc, const std::string& name, const Vec& v) const {
    Dataset(loc, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, v.data(), {static_cast<hsize_t>(v.size())});
  }
};

// ---- reading --------------------------------------------------------------------------

struct Reader {
  std::string path;
  hid_t file = -1;

  [[noreturn]] void Fail(const std::string& what) const { ThrowInput("policy file '{}': {}", path, what); }
  bool HasAttr(const std::string& name) const { return H5Aexists(file, name.c_str()) > 0; }
  /// The attribute `name`, which must hold exactly one value (it is read into one).
  H5Handle OpenAttr(const std::string& name) const {
    if (!HasAttr(name)) Fail("missing attribute '" + name + "' (not an advshield policy file?)");
    const hid_t a = H5Aopen(file, name.c_str(), H5P_DEFAULT);
    if (a >= 0) {
      const hid_t space = H5Aget_space(a);
      const hssize_t n = space >= 0 ? H5Sget_simple_extent_npoints(space) : -1;
      if (space >= 0) H5Sclose(space);
      if (n != 1) {
        H5Aclose(a);
        Fail("attribute '" + name + "' holds " + std::to_string(n) + " values where one is expected");
      }
    }
    return H5Handle(a, H5Aclose);
  }
  std::string String(const std::string& name) const {
    H5Handle a = OpenAttr(name);
    if (!a.ok()) Fail("cannot open attribute '" + name + "'");
    H5Handle type(H5Aget_type(a.get()), H5Tclose);
    if (H5Tget_class(type.get()) != H5T_STRING) Fail("attribute '" + name + "' is not a string");
    if (H5Tis_variable_str(type.get()) > 0) {
      char* s = nullptr;
      H5Handle mem(H5Tcopy(H5T_C_S1), H5Tclose);
      H5Tset_size(mem.get(), H5T_VARIABLE);
      if (H5Aread(a.get(), mem.get(), &s) < 0 || s == nullptr) Fail("cannot read attribute '" + name + "'");
      std::string out(s);
      H5free_memory(s);
      return out;
    }
    const size_t size = H5Tget_size(type.get());
    std::string buf(size, '\0');
    if (H5Aread(a.get(), type.get(), buf.data()) < 0) Fail("cannot read attribute '" + name + "'");
    return std::string(buf.c_str());
  }
  int64_t Int(const std::string& name) const {
    H5Handle a = OpenAttr(name);
    if (!a.ok()) Fail("cannot open attribute '" + name + "'");
    int64_t v = 0;
    if (H5Aread(a.get(), H5T_NATIVE_INT64, &v) < 0) Fail("attribute '" + name + "' is not an integer");
    return v;
  }
  double Double(const std::string& name) const {
    H5Handle a = OpenAttr(name);
    if (!a.ok()) Fail("cannot open attribute '" + name + "'");
    double v = 0;
    if (H5Aread(a.get(), H5T_NATIVE_DOUBLE, &v) < 0) Fail("attribute '" + name + "' is not a number");
    return v;
  }
  /// Reads a dataset of rank `rank`; returns its dims and fills `out` (row-major).
  std::vector<hsize_t> Read(const std::string& name, int rank, hid_t mem_type, std::vector<char>& out,
                            size_t elem) const {
    if (H5Lexists(file, name.c_str(), H5P_DEFAULT) <= 0) Fail("missing dataset '" + name + "'");
    H5Handle ds(H5Dopen2(file, name.c_str(), H5P_DEFAULT), H5Dclose);
    if (!ds.ok()) Fail("cannot open dataset '" + name + "'");
    H5Handle space(H5Dget_space(ds.get()), H5Sclose);
    const int r = H5Sget_simple_extent_ndims(space.get());
    if (r != rank) Fail("dataset '" + name + "' has rank " + std::to_string(r) + ", expected " + std::to_string(rank));
    std::vector<hsize_t> dims(static_cast<size_t>(rank));
    H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
    const uint64_t count = h5::CheckedElementCount(ds.get(), dims, name, path);
    out.resize(count * elem);
    if (count > 0 && H5Dread(ds.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0) {
      Fail("cannot read dataset '" + name + "' as numbers");
    }
    return dims;
  }
  Vec VecDouble(const std::string& name) const {
    std::vector<char> buf;
    const auto dims = Read(name, 1, H5T_NATIVE_DOUBLE, buf, sizeof(double));
    Vec v(static_cast<Eigen::Index>(dims[0]));
    if (!buf.empty()) std::memcpy(v.data(), buf.data(), buf.size());
    return v;
  }
};

std::vector<std::string> SplitComma(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(item);
  return out;
}

using RowMatF = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

}  // namespace

void SaveMlpPolicy(const std::string& path, const MlpPolicyData& data) {
  data.Validate("policy for '" + path + "'");
  h5::WriteFileAtomic(path, [&](const h5::Node& root) {
    Writer w{path};  // h5::CreateFile has silenced HDF5's own error printing
    const hid_t f = root.Id();
    w.AttrString(f, "format", kFormatName);
    w.AttrInt(f, "format_version", kPolicyFormatVersion);
    w.AttrString(f, "env", data.env);
    w.AttrString(f, "algorithm", data.algorithm);
    w.AttrInt(f, "seed", static_cast<int64_t>(data.seed));
    w.AttrInt(f, "training_steps", data.training_steps);
    w.AttrInt(f, "obs_dim", data.ObsDim());
    w.AttrInt(f, "action_dim", data.ActionDim());
    w.AttrInt(f, "num_layers", static_cast<int64_t>(data.weights.size()));
    std::string acts;
    for (size_t k = 0; k < data.activations.size(); ++k) {
      if (k > 0) acts.push_back(',');
      acts.append(ActivationName(data.activations[k]));
    }
    w.AttrString(f, "activations", acts);
    w.AttrString(f, "output_squash", OutputSquashName(data.squash));
    w.AttrInt(f, "normalize_obs", data.normalize_obs ? 1 : 0);
    w.AttrDouble(f, "obs_epsilon", data.obs_epsilon);
    w.AttrDouble(f, "obs_clip", data.obs_clip);
    const int n = data.ObsDim(), m = data.ActionDim();
    w.VecDouble(f, "obs_mean", data.normalize_obs ? data.obs_mean : Vec::Zero(n));
    w.VecDouble(f, "obs_var", data.normalize_obs ? data.obs_var : Vec::Ones(n));
    const bool scaled = data.squash != OutputSquash::kNone;
    w.VecDouble(f, "action_low", scaled ? data.action_low : Vec::Constant(m, -1.0));
    w.VecDouble(f, "action_high", scaled ? data.action_high : Vec::Constant(m, 1.0));
    H5Handle gcpl(H5Pcreate(H5P_GROUP_CREATE), H5Pclose);
    H5Pset_obj_track_times(gcpl.get(), false);
    H5Handle layers(H5Gcreate2(f, "layers", H5P_DEFAULT, gcpl.get(), H5P_DEFAULT), H5Gclose);
    if (!layers.ok()) w.Check(-1, "group layers");
    for (size_t k = 0; k < data.weights.size(); ++k) {
      H5Handle g(H5Gcreate2(layers.get(), std::to_string(k).c_str(), H5P_DEFAULT, gcpl.get(), H5P_DEFAULT), H5Gclose);
      if (!g.ok()) w.Check(-1, "group layers/" + std::to_string(k));
      const RowMatF W = data.weights[k];
      w.Dataset(g.get(), "weight", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, W.data(),
                {static_cast<hsize_t>(W.rows()), static_cast<hsize_t>(W.cols())});
      w.Dataset(g.get(), "bias", H5T_IEEE_F32LE, H5T_NATIVE_FLOAT, data.biases[k].data(),
                {static_cast<hsize_t>(data.biases[k].size())});
    }
  });
}

MlpPolicyData ReadMlpPolicy(const std::string& path) {
  QuietH5 quiet;
  if (!std::filesystem::exists(path)) ThrowInput("policy file '{}' does not exist", path);
  if (H5Fis_hdf5(path.c_str()) <= 0) ThrowInput("policy file '{}' is not an HDF5 file (docs/policy-format.md)", path);
  H5Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!file.ok()) ThrowInput("cannot open policy file '{}'", path);
  Reader r{path, file.get()};
  const std::string format = r.String("format");
  if (format != kFormatName) r.Fail("attribute format is '" + format + "', expected '" + kFormatName + "'");
  const int64_t version = r.Int("format_version");
  if (version < 1 || version > kPolicyFormatVersion) {
    r.Fail("format_version " + std::to_string(version) + " is not supported (this build reads 1.." +
           std::to_string(kPolicyFormatVersion) + ")");
  }
  MlpPolicyData d;
  d.env = r.String("env");
  d.algorithm = r.String("algorithm");
  d.seed = static_cast<uint64_t>(r.Int("seed"));
  d.training_steps = r.Int("training_steps");
  const int64_t num_layers = r.Int("num_layers");
  if (num_layers < 1 || num_layers > 1000) r.Fail("num_layers " + std::to_string(num_layers) + " must be in 1..1000");
  const auto acts = SplitComma(r.String("activations"));
  if (static_cast<int64_t>(acts.size()) != num_layers) {
    r.Fail("'activations' lists " + std::to_string(acts.size()) + " entries but num_layers is " +
           std::to_string(num_layers));
  }
  for (const auto& a : acts) d.activations.push_back(ParseActivation(a, "policy file '" + path + "'"));
  d.squash = ParseOutputSquash(r.String("output_squash"), "policy file '" + path + "'");
  d.normalize_obs = r.Int("normalize_obs") != 0;
  d.obs_epsilon = r.Double("obs_epsilon");
  d.obs_clip = r.Double("obs_clip");
  d.obs_mean = r.VecDouble("obs_mean");
  d.obs_var = r.VecDouble("obs_var");
  d.action_low = r.VecDouble("action_low");
  d.action_high = r.VecDouble("action_high");
  for (int64_t k = 0; k < num_layers; ++k) {
    std::vector<char> buf;
    const std::string base = "layers/" + std::to_string(k) + "/";
    auto dims = r.Read(base + "weight", 2, H5T_NATIVE_FLOAT, buf, sizeof(float));
    RowMatF W(static_cast<Eigen::Index>(dims[0]), static_cast<Eigen::Index>(dims[1]));
    if (!buf.empty()) std::memcpy(W.data(), buf.data(), buf.size());  // (an empty layer has no data pointer)
    d.weights.push_back(W);
    dims = r.Read(base + "bias", 1, H5T_NATIVE_FLOAT, buf, sizeof(float));
    VecF b(static_cast<Eigen::Index>(dims[0]));
    if (!buf.empty()) std::memcpy(b.data(), buf.data(), buf.size());
    d.biases.push_back(b);
  }
  const int64_t obs_dim = r.Int("obs_dim"), action_dim = r.Int("action_dim");
  d.Validate("policy file '" + path + "'");
  if (obs_dim != d.ObsDim() || action_dim != d.ActionDim()) {
    r.Fail("attributes say obs_dim " + std::to_string(obs_dim) + ", action_dim " + std::to_string(action_dim) +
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
