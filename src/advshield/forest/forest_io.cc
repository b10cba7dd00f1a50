// HDF5 file format of RandomForest (docs/forest.md "File format"): the datasets and
// attributes of WriteTo at the root of the file, plus format, version and metadata.
#include <cmath>
#include <filesystem>

#include "advshield/core/error.h"
#include "advshield/forest/forest.h"
#include "advshield/io/hdf5.h"

namespace advshield::forest {
namespace {

constexpr const char* kFormat = "advshield-random-forest";
constexpr int64_t kVersion = 1;

const char* ClassWeightName(ClassWeight w) { return w == ClassWeight::kBalanced ? "balanced" : "none"; }

}  // namespace

void RandomForest::Save(const std::string& path) const {
  if (tree_root_.empty()) ThrowInput("cannot save forest to '{}': the forest is empty (call Fit first)", path);
  constexpr size_t kMaxMetadata = 60000;  // HDF5 keeps attributes below 64 KiB
  if (metadata_.size() > kMaxMetadata) {
    ThrowInput("cannot save forest to '{}': metadata is {} bytes, at most {} are supported", path, metadata_.size(),
               kMaxMetadata);
  }
  try {
    h5::WriteFileAtomic(path, [&](const h5::Node& f) {
      f.SetAttr("format", std::string(kFormat));
      f.SetAttr("version", kVersion);
      f.SetAttr("metadata", metadata_);
      WriteTo(f);
    });
  } catch (const InputError& e) {
    ThrowInput("cannot write forest file '{}': {}", path, e.what());
  }
}

RandomForest RandomForest::Load(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    ThrowInput("forest file '{}' does not exist; train a forest first", path);
  h5::Node f;
  try {
    f = h5::OpenFile(path);
  } catch (const InputError&) {
    ThrowInput("forest file '{}' is not an HDF5 file; pass a file written by advshield", path);
  }
  if (!f.HasAttr("format") || f.GetString("format") != kFormat) {
    ThrowInput("file '{}' is not an advshield random forest (format attribute is not '{}')", path, kFormat);
  }
  const int64_t version = f.GetInt("version");
  if (version != kVersion) {
    ThrowInput("forest file '{}' has format version {}; this advshield reads version {}", path, version, kVersion);
  }
  RandomForest rf = ReadFrom(f);
  if (f.HasAttr("metadata")) rf.metadata_ = f.GetString("metadata");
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
        if (node.feature >= n_features_)
          bad(fmt::format("node {} splits on feature {} of {}", i, node.feature, n_features_));
        if (i + 1 >= end || node.child <= i + 1 || node.child >= end) {
          bad(fmt::format("node {} has right child {} outside ({}, {}) of its tree", i, node.child, i + 1, end));
        }
        if (std::isnan(node.threshold)) bad(fmt::format("node {} has a NaN threshold", i));
      } else {
        if (node.feature != -1) bad(fmt::format("node {} has feature {}", i, node.feature));
        if (node.child < 0 || node.child >= L)
          bad(fmt::format("leaf node {} refers to leaf {} of {}", i, node.child, L));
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
  // Reads dataset `name` of shape rows (cols = 0) or rows x cols.
  auto read = [&](const char* name, int64_t rows, int64_t cols, auto reader) {
    if (!g.Has(name)) bad(fmt::format("dataset '{}' is missing", name));
    std::vector<uint64_t> dims;
    auto v = (g.*reader)(name, &dims);
    const std::vector<uint64_t> want =
        cols == 0 ? std::vector<uint64_t>{static_cast<uint64_t>(rows)}
                  : std::vector<uint64_t>{static_cast<uint64_t>(rows), static_cast<uint64_t>(cols)};
    if (dims != want) {
      auto text = [](const std::vector<uint64_t>& s) {
        return s.size() == 2 ? fmt::format("{}x{}", s[0], s[1])
               : s.empty()   ? std::string("()")
                             : fmt::format("{}", s[0]);
      };
      bad(fmt::format("dataset '{}' has shape {} but {} is expected", name, text(dims), text(want)));
    }
    return v;
  };
  rf.tree_root_ = read("tree_root", T, 0, &h5::Node::ReadInts);
  const std::vector<int32_t> feature = read("feature", N, 0, &h5::Node::ReadInts);
  const std::vector<double> threshold = read("threshold", N, 0, &h5::Node::ReadDoubles);
  const std::vector<int32_t> child = read("child", N, 0, &h5::Node::ReadInts);
  rf.leaf_value_ = read("leaf_value", L, K, &h5::Node::ReadDoubles);
  const std::vector<double> importances = read("importances", d, 0, &h5::Node::ReadDoubles);
  rf.nodes_.resize(static_cast<size_t>(N));
  for (int64_t i = 0; i < N; ++i) rf.nodes_[i] = Node{threshold[i], feature[i], child[i]};
  rf.importances_ = Eigen::Map<const Vec>(importances.data(), d);
  rf.Validate(path);
  return rf;
}

}  // namespace advshield::forest
