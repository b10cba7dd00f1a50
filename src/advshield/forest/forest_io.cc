// HDF5 file format of RandomForest (docs/forest.md "File format").
#include <hdf5.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "advshield/core/error.h"
#include "advshield/forest/forest.h"
#include "advshield/io/hdf5.h"

namespace advshield::forest {
namespace {

constexpr const char* kFormat = "advshield-random-forest";
constexpr int kVersion = 1;

// Silences HDF5's own error printing for the lifetime of the object.
class QuietHdf5 {
 public:
  QuietHdf5() {
    H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietHdf5() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }
  QuietHdf5(const QuietHdf5&) = delete;
  QuietHdf5& operator=(const QuietHdf5&) = delete;

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
};

// Closes an HDF5 handle with the given close function.
class Handle {
 public:
  Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~Handle() {
    if (id_ >= 0) close_(id_);
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

// ---- writing -------------------------------------------------------------------------

struct Writer {
  hid_t file;
  std::string path;

  void Fail(const std::string& what) const {
    ThrowInput("cannot write forest file '{}': writing {} failed (disk full or not writable?)", path, what);
  }

  template <typename T>
  void Dataset(const char* name, hid_t type, const T* data, hsize_t rows, hsize_t cols = 0) const {
    const hsize_t dims[2] = {rows, cols};
    Handle space(H5Screate_simple(cols == 0 ? 1 : 2, dims, nullptr), H5Sclose);
    Handle ds(H5Dcreate2(file, name, type, space.get(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
    if (!space.ok() || !ds.ok()) Fail(name);
    if (rows > 0 && H5Dwrite(ds.get(), type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0) {
      Fail(name);
    }
  }

  void IntAttr(const char* name, int64_t value) const {
    Handle space(H5Screate(H5S_SCALAR), H5Sclose);
    Handle a(H5Acreate2(file, name, H5T_STD_I64LE, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    if (!a.ok() || H5Awrite(a.get(), H5T_NATIVE_INT64, &value) < 0) Fail(name);
  }

  void StringAttr(const char* name, const std::string& value) const {
    Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
    H5Tset_size(type.get(), std::max<size_t>(1, value.size()));
    H5Tset_strpad(type.get(), H5T_STR_NULLPAD);
    Handle space(H5Screate(H5S_SCALAR), H5Sclose);
    Handle a(H5Acreate2(file, name, type.get(), space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
    std::string buf = value.empty() ? std::string(1, '\0') : value;
    if (!a.ok() || H5Awrite(a.get(), type.get(), buf.data()) < 0) Fail(name);
  }
};

// ---- reading -------------------------------------------------------------------------

struct Reader {
  hid_t file;
  std::string path;

  [[noreturn]] void Bad(const std::string& what) const {
    ThrowInput("forest file '{}' is invalid: {}; write it again with advshield (RandomForest::Save)", path, what);
  }

  bool HasAttr(const char* name) const { return H5Aexists(file, name) > 0; }

  int64_t IntAttr(const char* name) const {
    if (!HasAttr(name)) Bad(fmt::format("attribute '{}' is missing", name));
    Handle a(H5Aopen(file, name, H5P_DEFAULT), H5Aclose);
    Handle space(a.ok() ? H5Aget_space(a.get()) : -1, H5Sclose);
    int64_t v = 0;
    if (!space.ok() || H5Sget_simple_extent_npoints(space.get()) != 1 ||
        H5Aread(a.get(), H5T_NATIVE_INT64, &v) < 0) {
      Bad(fmt::format("attribute '{}' is not an integer scalar", name));
    }
    return v;
  }

  std::string StringAttr(const char* name) const {
    if (!HasAttr(name)) Bad(fmt::format("attribute '{}' is missing", name));
    Handle a(H5Aopen(file, name, H5P_DEFAULT), H5Aclose);
    Handle type(a.ok() ? H5Aget_type(a.get()) : -1, H5Tclose);
    if (!type.ok() || H5Tget_class(type.get()) != H5T_STRING) Bad(fmt::format("attribute '{}' is not a string", name));
    if (H5Tis_variable_str(type.get()) > 0) {
      Handle mem(H5Tcopy(H5T_C_S1), H5Tclose);
      H5Tset_size(mem.get(), H5T_VARIABLE);
      char* s = nullptr;
      if (H5Aread(a.get(), mem.get(), &s) < 0 || s == nullptr) Bad(fmt::format("attribute '{}' is unreadable", name));
      std::string out(s);
      H5free_memory(s);
      return out;
    }
    const size_t size = H5Tget_size(type.get());
    std::string buf(size, '\0');
    if (H5Aread(a.get(), type.get(), buf.data()) < 0) Bad(fmt::format("attribute '{}' is unreadable", name));
    buf.resize(std::strlen(buf.c_str()));
    return buf;
  }

  // Reads a dataset of the expected rank and shape (cols = 0 for 1-D) into out.
  template <typename T>
  void Dataset(const char* name, hid_t mem_type, hsize_t rows, hsize_t cols, std::vector<T>& out) const {
    if (H5Lexists(file, name, H5P_DEFAULT) <= 0) Bad(fmt::format("dataset '{}' is missing", name));
    Handle ds(H5Dopen2(file, name, H5P_DEFAULT), H5Dclose);
    Handle space(ds.ok() ? H5Dget_space(ds.get()) : -1, H5Sclose);
    if (!space.ok()) Bad(fmt::format("dataset '{}' is unreadable", name));
    const int rank = H5Sget_simple_extent_ndims(space.get());
    hsize_t dims[2] = {0, 0};
    const int want_rank = cols == 0 ? 1 : 2;
    if (rank != want_rank || H5Sget_simple_extent_dims(space.get(), dims, nullptr) < 0 || dims[0] != rows ||
        (want_rank == 2 && dims[1] != cols)) {
      Bad(fmt::format("dataset '{}' has shape {} but {} is expected", name,
                      rank == 2 ? fmt::format("{}x{}", dims[0], dims[1]) : fmt::format("{}", dims[0]),
                      want_rank == 2 ? fmt::format("{}x{}", rows, cols) : fmt::format("{}", rows)));
    }
    out.resize(static_cast<size_t>(rows) * (cols == 0 ? 1 : cols));
    if (!out.empty() && H5Dread(ds.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0) {
      Bad(fmt::format("dataset '{}' could not be read as numbers", name));
    }
  }
};

const char* ClassWeightName(ClassWeight w) { return w == ClassWeight::kBalanced ? "balanced" : "none"; }

}  // namespace

void RandomForest::Save(const std::string& path) const {
  if (tree_root_.empty()) ThrowInput("cannot save forest to '{}': the forest is empty (call Fit first)", path);
  constexpr size_t kMaxMetadata = 60000;  // HDF5 keeps attributes below 64 KiB
  if (metadata_.size() > kMaxMetadata) {
    ThrowInput("cannot save forest to '{}': metadata is {} bytes, at most {} are supported", path, metadata_.size(),
               kMaxMetadata);
  }
  namespace fs = std::filesystem;
  const fs::path target(path);
  const fs::path tmp = target.parent_path() / (target.filename().string() + ".tmp." + std::to_string(getpid()));
  QuietHdf5 quiet;
  {
    Handle file(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
    if (!file.ok()) {
      ThrowInput("cannot write forest file '{}': cannot create '{}' (does the directory exist and is it writable?)",
                 path, tmp.string());
    }
    Writer w{file.get(), path};
    try {
      w.StringAttr("format", kFormat);
      w.IntAttr("version", kVersion);
      w.IntAttr("n_features", n_features_);
      w.IntAttr("n_classes", n_classes_);
      w.IntAttr("n_trees", NumTrees());
      w.IntAttr("n_nodes", NumNodes());
      w.IntAttr("n_leaves", static_cast<int64_t>(leaf_value_.size() / n_classes_));
      w.IntAttr("opt_max_depth", options_.max_depth);
      w.IntAttr("opt_min_samples_split", options_.min_samples_split);
      w.IntAttr("opt_min_samples_leaf", options_.min_samples_leaf);
      w.IntAttr("opt_max_features", options_.max_features);
      w.IntAttr("opt_bootstrap", options_.bootstrap ? 1 : 0);
      w.StringAttr("opt_class_weight", ClassWeightName(options_.class_weight));
      w.StringAttr("metadata", metadata_);

      const size_t N = nodes_.size();
      std::vector<int32_t> feature(N), child(N);
      std::vector<double> threshold(N);
      for (size_t i = 0; i < N; ++i) {
        feature[i] = nodes_[i].feature;
        child[i] = nodes_[i].child;
        threshold[i] = nodes_[i].threshold;
      }
      w.Dataset("tree_root", H5T_NATIVE_INT32, tree_root_.data(), tree_root_.size());
      w.Dataset("feature", H5T_NATIVE_INT32, feature.data(), N);
      w.Dataset("threshold", H5T_NATIVE_DOUBLE, threshold.data(), N);
      w.Dataset("child", H5T_NATIVE_INT32, child.data(), N);
      w.Dataset("leaf_value", H5T_NATIVE_DOUBLE, leaf_value_.data(), leaf_value_.size() / n_classes_, n_classes_);
      w.Dataset("importances", H5T_NATIVE_DOUBLE, importances_.data(), n_features_);
      if (H5Fflush(file.get(), H5F_SCOPE_LOCAL) < 0) w.Fail("the file");
    } catch (...) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw;
    }
  }
  std::error_code ec;
  fs::rename(tmp, target, ec);
  if (ec) {
    fs::remove(tmp, ec);
    ThrowInput("cannot write forest file '{}': renaming the temporary file failed", path);
  }
}

RandomForest RandomForest::Load(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) ThrowInput("forest file '{}' does not exist; train a forest first", path);
  QuietHdf5 quiet;
  if (H5Fis_hdf5(path.c_str()) <= 0) ThrowInput("forest file '{}' is not an HDF5 file; pass a file written by advshield", path);
  Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (!file.ok()) ThrowInput("forest file '{}' cannot be opened as HDF5", path);
  Reader r{file.get(), path};
  if (!r.HasAttr("format") || r.StringAttr("format") != kFormat) {
    ThrowInput("file '{}' is not an advshield random forest (format attribute is not '{}')", path, kFormat);
  }
  const int64_t version = r.IntAttr("version");
  if (version != kVersion) {
    ThrowInput("forest file '{}' has format version {}; this advshield reads version {}", path, version, kVersion);
  }
  const int64_t d = r.IntAttr("n_features"), K = r.IntAttr("n_classes"), T = r.IntAttr("n_trees");
  const int64_t N = r.IntAttr("n_nodes"), L = r.IntAttr("n_leaves");
  constexpr int64_t kMax = (int64_t{1} << 31) - 1;
  if (d < 1 || d > kMax) r.Bad(fmt::format("n_features = {} is out of range", d));
  if (K < 1 || K > kMax) r.Bad(fmt::format("n_classes = {} is out of range", K));
  if (T < 1 || T > kMax) r.Bad(fmt::format("n_trees = {} is out of range", T));
  if (N < T || N > kMax) r.Bad(fmt::format("n_nodes = {} is out of range for {} trees", N, T));
  if (L < T || L > N) r.Bad(fmt::format("n_leaves = {} is out of range for {} nodes", L, N));

  RandomForest rf;
  rf.n_features_ = static_cast<int>(d);
  rf.n_classes_ = static_cast<int>(K);
  rf.options_.n_trees = static_cast<int>(T);
  rf.options_.n_classes = static_cast<int>(K);
  if (r.HasAttr("opt_max_depth")) rf.options_.max_depth = static_cast<int>(r.IntAttr("opt_max_depth"));
  if (r.HasAttr("opt_min_samples_split")) rf.options_.min_samples_split = static_cast<int>(r.IntAttr("opt_min_samples_split"));
  if (r.HasAttr("opt_min_samples_leaf")) rf.options_.min_samples_leaf = static_cast<int>(r.IntAttr("opt_min_samples_leaf"));
  if (r.HasAttr("opt_max_features")) rf.options_.max_features = static_cast<int>(r.IntAttr("opt_max_features"));
  if (r.HasAttr("opt_bootstrap")) rf.options_.bootstrap = r.IntAttr("opt_bootstrap") != 0;
  if (r.HasAttr("opt_class_weight")) {
    rf.options_.class_weight = r.StringAttr("opt_class_weight") == "balanced" ? ClassWeight::kBalanced : ClassWeight::kUniform;
  }

  if (r.HasAttr("metadata")) rf.metadata_ = r.StringAttr("metadata");

  std::vector<int32_t> feature, child;
  std::vector<double> threshold, importances;
  r.Dataset("tree_root", H5T_NATIVE_INT32, T, 0, rf.tree_root_);
  r.Dataset("feature", H5T_NATIVE_INT32, N, 0, feature);
  r.Dataset("threshold", H5T_NATIVE_DOUBLE, N, 0, threshold);
  r.Dataset("child", H5T_NATIVE_INT32, N, 0, child);
  r.Dataset("leaf_value", H5T_NATIVE_DOUBLE, L, K, rf.leaf_value_);
  r.Dataset("importances", H5T_NATIVE_DOUBLE, d, 0, importances);
  rf.nodes_.resize(N);
  for (int64_t i = 0; i < N; ++i) rf.nodes_[i] = Node{threshold[i], feature[i], child[i]};
  rf.importances_ = Eigen::Map<const Vec>(importances.data(), d);
  rf.Validate(path);
  return rf;
}

void RandomForest::Validate(const std::string& where) const {
  auto bad = [&](const std::string& what) {
    ThrowInput("forest file '{}' is invalid: {}; write it again with advshield (RandomForest::Save)", where, what);
  };
  const int64_t N = NumNodes(), T = NumTrees(), L = static_cast<int64_t>(leaf_value_.size()) / n_classes_;
  int64_t leaves = 0;
  for (int64_t t = 0; t < T; ++t) {
    const int64_t begin = tree_root_[t], end = t + 1 < T ? tree_root_[t + 1] : N;
    if (begin < 0 || begin >= end || end > N || (t == 0 && begin != 0)) {
      bad(fmt::format("tree {} has root {} outside the node range", t, begin));
    }
    for (int64_t i = begin; i < end; ++i) {
      const Node& node = nodes_[i];
      if (node.feature >= 0) {
        // both children (i + 1 and child) lie after their parent inside the same tree, so
        // every path terminates
        if (node.feature >= n_features_) bad(fmt::format("node {} splits on feature {} of {}", i, node.feature, n_features_));
        if (i + 1 >= end || node.child <= i + 1 || node.child >= end) {
          bad(fmt::format("node {} has right child {} outside ({}, {}) of its tree", i, node.child, i + 1, end));
        }
        if (std::isnan(node.threshold)) bad(fmt::format("node {} has a NaN threshold", i));
      } else {
        if (node.feature != -1) bad(fmt::format("node {} has feature {}", i, node.feature));
        if (node.child < 0 || node.child >= L) bad(fmt::format("leaf node {} refers to leaf {} of {}", i, node.child, L));
        ++leaves;
      }
    }
  }
  if (leaves != L) bad(fmt::format("{} leaf nodes but {} leaf value rows", leaves, L));
  for (int64_t l = 0; l < L; ++l) {
    double s = 0.0;
    for (int k = 0; k < n_classes_; ++k) {
      const double v = leaf_value_[l * n_classes_ + k];
      if (!(v >= 0.0 && v <= 1.0)) bad(fmt::format("leaf {} has class fraction {}", l, v));
      s += v;
    }
    if (std::abs(s - 1.0) > 1e-9) bad(fmt::format("leaf {} class fractions sum to {}", l, s));
  }
  if (!importances_.allFinite()) bad("importances are not finite");
}

// ---- inside another file (e.g. a detector) ---------------------------------------------

void RandomForest::WriteTo(const h5::Node& g) const {
  if (tree_root_.empty()) ThrowInput("cannot write forest into '{}': the forest is empty (call Fit first)", g.File());
  g.SetAttr("n_features", static_cast<int64_t>(n_features_));
  g.SetAttr("n_classes", static_cast<int64_t>(n_classes_));
  g.SetAttr("n_trees", static_cast<int64_t>(NumTrees()));
  g.SetAttr("n_nodes", NumNodes());
  g.SetAttr("n_leaves", static_cast<int64_t>(leaf_value_.size() / n_classes_));
  g.SetAttr("opt_max_depth", static_cast<int64_t>(options_.max_depth));
  g.SetAttr("opt_min_samples_split", static_cast<int64_t>(options_.min_samples_split));
  g.SetAttr("opt_min_samples_leaf", static_cast<int64_t>(options_.min_samples_leaf));
  g.SetAttr("opt_max_features", static_cast<int64_t>(options_.max_features));
  g.SetAttr("opt_bootstrap", static_cast<int64_t>(options_.bootstrap ? 1 : 0));
  g.SetAttr("opt_class_weight", std::string(ClassWeightName(options_.class_weight)));
  const size_t N = nodes_.size();
  std::vector<int32_t> feature(N), child(N);
  std::vector<double> threshold(N);
  for (size_t i = 0; i < N; ++i) {
    feature[i] = nodes_[i].feature;
    child[i] = nodes_[i].child;
    threshold[i] = nodes_[i].threshold;
  }
  g.Write("tree_root", tree_root_, {tree_root_.size()});
  g.Write("feature", feature, {N});
  g.Write("threshold", threshold, {N});
  g.Write("child", child, {N});
  g.Write("leaf_value", leaf_value_, {leaf_value_.size() / n_classes_, static_cast<uint64_t>(n_classes_)});
  g.Write("importances", std::vector<double>(importances_.data(), importances_.data() + importances_.size()),
          {static_cast<uint64_t>(n_features_)});
}

RandomForest RandomForest::ReadFrom(const h5::Node& g) {
  const std::string& path = g.File();
  auto bad = [&](const std::string& what) {
    ThrowInput("forest in '{}' is invalid: {}; write it again with advshield", path, what);
  };
  const int64_t d = g.GetInt("n_features"), K = g.GetInt("n_classes"), T = g.GetInt("n_trees");
  const int64_t N = g.GetInt("n_nodes"), L = g.GetInt("n_leaves");
  constexpr int64_t kMax = (int64_t{1} << 31) - 1;
  if (d < 1 || d > kMax) bad(fmt::format("n_features = {} is out of range", d));
  if (K < 1 || K > kMax) bad(fmt::format("n_classes = {} is out of range", K));
  if (T < 1 || T > kMax) bad(fmt::format("n_trees = {} is out of range", T));
  if (N < T || N > kMax) bad(fmt::format("n_nodes = {} is out of range for {} trees", N, T));
  if (L < T || L > N) bad(fmt::format("n_leaves = {} is out of range for {} nodes", L, N));
  RandomForest rf;
  rf.n_features_ = static_cast<int>(d);
  rf.n_classes_ = static_cast<int>(K);
  rf.options_.n_trees = static_cast<int>(T);
  rf.options_.n_classes = static_cast<int>(K);
  rf.options_.max_depth = static_cast<int>(g.GetInt("opt_max_depth"));
  rf.options_.min_samples_split = static_cast<int>(g.GetInt("opt_min_samples_split"));
  rf.options_.min_samples_leaf = static_cast<int>(g.GetInt("opt_min_samples_leaf"));
  rf.options_.max_features = static_cast<int>(g.GetInt("opt_max_features"));
  rf.options_.bootstrap = g.GetInt("opt_bootstrap") != 0;
  rf.options_.class_weight = ParseClassWeight(g.GetString("opt_class_weight"));
  auto shape = [&](const char* name, const std::vector<uint64_t>& dims, int64_t rows, int64_t cols) {
    const bool ok = cols == 0 ? dims.size() == 1 && static_cast<int64_t>(dims[0]) == rows
                              : dims.size() == 2 && static_cast<int64_t>(dims[0]) == rows &&
                                    static_cast<int64_t>(dims[1]) == cols;
    if (!ok) bad(fmt::format("dataset '{}' does not have {} rows{}", name, rows, cols ? fmt::format(" x {}", cols) : ""));
  };
  std::vector<uint64_t> dims;
  rf.tree_root_ = g.ReadInts("tree_root", &dims);
  shape("tree_root", dims, T, 0);
  const std::vector<int32_t> feature = g.ReadInts("feature", &dims);
  shape("feature", dims, N, 0);
  const std::vector<double> threshold = g.ReadDoubles("threshold", &dims);
  shape("threshold", dims, N, 0);
  const std::vector<int32_t> child = g.ReadInts("child", &dims);
  shape("child", dims, N, 0);
  rf.leaf_value_ = g.ReadDoubles("leaf_value", &dims);
  shape("leaf_value", dims, L, K);
  const std::vector<double> importances = g.ReadDoubles("importances", &dims);
  shape("importances", dims, d, 0);
  rf.nodes_.resize(static_cast<size_t>(N));
  for (int64_t i = 0; i < N; ++i) rf.nodes_[i] = Node{threshold[i], feature[i], child[i]};
  rf.importances_ = Eigen::Map<const Vec>(importances.data(), d);
  rf.Validate(path);
  return rf;
}

}  // namespace advshield::forest
