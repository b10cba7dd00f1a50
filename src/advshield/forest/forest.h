// Random-forest classifier (CART trees, Gini impurity, bootstrap) with mean-decrease-in-
// impurity feature importances, following scikit-learn's RandomForestClassifier.
// Used for feature selection of the two-stage attack and as a detector (docs/forest.md).
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "advshield/core/schema.h"
#include "advshield/core/types.h"

namespace advshield::h5 {
class Node;
}  // namespace advshield::h5

namespace advshield::forest {

/// Per-class sample weights used in the Gini criterion.
enum class ClassWeight {
  kUniform,   ///< every sample weighs 1 (times its bootstrap count).
  kBalanced,  ///< class k weighs n / (K * n_k), like sklearn's class_weight="balanced".
};

/// Parses "none" | "balanced"; throws InputError otherwise.
ClassWeight ParseClassWeight(const std::string& text);

/// Training options; defaults are the paper's detector forest (100 trees, max depth 50).
struct ForestOptions {
  int n_trees = 100;                                 ///< Number of trees (>= 1).
  int max_depth = 50;                                ///< Depth limit (root = depth 0); 0 = unlimited.
  int min_samples_split = 2;                         ///< A node with fewer (distinct in-bag) samples is a leaf (>= 2).
  int min_samples_leaf = 1;                          ///< Each child keeps at least this many samples (>= 1).
  int max_features = -1;                             ///< Features tried per split: -1 = floor(sqrt(d)), 0 = all d.
  bool bootstrap = true;                             ///< Each tree sees n samples drawn with replacement.
  ClassWeight class_weight = ClassWeight::kUniform;  ///< Class weighting (attack data are imbalanced).
  int n_classes = 0;                                 ///< Number of classes K; 0 = max(y) + 1.
  int threads = 1;  ///< Trees fitted in parallel (0 = all cores); result independent of it.
};

/// The schema of ForestOptions (core/schema.h): the keys of the pipeline's forests (feature
/// ranking, forest detector) and `detector train`'s flags. The class weighting, class count and
/// threads are the caller's.
template <class V>
void VisitFields(V& v, ForestOptions& o) {
  v("trees", o.n_trees, "forest: number of trees", schema::AtLeast(1));
  v("max_depth", o.max_depth, "forest: depth limit (0 = unlimited)", schema::AtLeast(0));
  v("min_samples_split", o.min_samples_split, "forest: fewest samples a node splits", schema::AtLeast(2));
  v("min_samples_leaf", o.min_samples_leaf, "forest: fewest samples in a leaf", schema::AtLeast(1));
  v("max_features", o.max_features, "forest: features tried per split (-1 = sqrt(d), 0 = all)", schema::AtLeast(-1));
  v("bootstrap", o.bootstrap, "forest: each tree sees a bootstrap sample");
}

/// An ensemble of binary decision trees stored as flat node arrays.
/// Prediction is allocation-free and thread-safe (the object is immutable after Fit/Load).
class RandomForest {
 public:
  /// An empty forest (no trees); use Fit or Load.
  RandomForest() = default;

  /// Fits the forest. X: n x d (row = sample), finite; y: n labels in [0, K) (binary use:
  /// 0 = safe, 1 = unsafe). Tree t draws its randomness from StreamSeed(seed, t), so the
  /// result is identical for any options.threads. Throws InputError on bad shapes/options.
  static RandomForest Fit(const RowMat& X, std::span<const int> y, const ForestOptions& options, uint64_t seed);

  /// Mean over trees of the leaf class fractions: proba[k] = P(class k | x), size K, sums to 1.
  /// x has size NumFeatures(). Allocation-free; throws InputError on size mismatch.
  void PredictProba(std::span<const double> x, std::span<double> proba) const;
  /// PredictProba for every row of X (n x d); returns n x K, bit-identical to the one-row
  /// call. Blocks of rows run in parallel on `threads` (0 = all cores).
  RowMat PredictProba(const RowMat& X, int threads = 1) const;
  /// Most probable class of each row of X (ties: lowest class index).
  std::vector<int> Predict(const RowMat& X, int threads = 1) const;

  /// Mean decrease in Gini impurity per feature (size d): per tree sum over split nodes of
  /// w_node*G_node - w_left*G_left - w_right*G_right, normalised per tree, averaged over
  /// the trees that split at all, normalised to sum 1 (all zeros if no tree splits).
  const Vec& FeatureImportances() const { return importances_; }

  int NumFeatures() const { return n_features_; }                           ///< d.
  int NumClasses() const { return n_classes_; }                             ///< K.
  int NumTrees() const { return static_cast<int>(tree_root_.size()); }      ///< T.
  int64_t NumNodes() const { return static_cast<int64_t>(nodes_.size()); }  ///< All trees.
  int64_t NumLeaves() const { return NumNodes() - NumSplits(); }            ///< Leaves of all trees.
  /// Depth of the deepest leaf over all trees (root = 0).
  int MaxDepth() const;
  /// Options used to fit the forest (informational after Load).
  const ForestOptions& Options() const { return options_; }
  /// Free-form text stored with the forest (e.g. JSON naming the env and the observation
  /// variables of a detector, so that a caller can reject a forest trained for another env).
  const std::string& Metadata() const { return metadata_; }
  /// Sets the text Metadata() returns and Save stores (at most 60,000 bytes).
  void SetMetadata(std::string text) { metadata_ = std::move(text); }

  /// Writes the forest to an HDF5 file (format in docs/forest.md), atomically: a temporary
  /// file next to `path` renamed into place. Throws InputError if it cannot be written.
  /// Save and Load call the (not thread-safe) HDF5 library: do not run them concurrently
  /// with other HDF5 calls.
  void Save(const std::string& path) const;
  /// Reads a file written by Save; checks the format tag, version and every shape and index.
  /// Throws InputError naming the file and the problem.
  static RandomForest Load(const std::string& path);
  /// Writes the forest (the attributes and datasets of the Save layout, without the format
  /// tag) into an open HDF5 group of another file, e.g. a detector file.
  void WriteTo(const h5::Node& group) const;
  /// Reads a forest written by WriteTo from `group`, checking every shape and index;
  /// throws InputError naming the group's file.
  static RandomForest ReadFrom(const h5::Node& group);

  /// One tree node (16 bytes). Split: x[feature] <= threshold goes to the left child, which
  /// is always the next node (this index + 1), else to `child` (forest-global index).
  /// Leaf: feature = -1 and `child` is the leaf's row of class fractions.
  struct Node {
    double threshold = 0.0;
    int32_t feature = -1;
    int32_t child = 0;
  };

 private:
  int64_t NumSplits() const;
  void Validate(const std::string& where) const;  // structural checks (Load)

  int n_features_ = 0;
  int n_classes_ = 0;
  ForestOptions options_;
  std::vector<Node> nodes_;         // all trees, depth-first per tree
  std::vector<int32_t> tree_root_;  // root node index of each tree (size T)
  std::vector<double> leaf_value_;  // leaves x K class fractions
  Vec importances_;                 // d
  std::string metadata_;
};

/// A parsed feature selector: keep the top `k` features, or the top `percent` % of them.
struct FeatureSelector {
  bool by_percent = false;  ///< top-pct (true) or top-k (false).
  int k = 0;                ///< "top-k:K" (K >= 1).
  double percent = 0.0;     ///< "top-pct:P" (0 < P <= 100).

  /// Number of features kept out of d: k (must be <= d) or max(1, ceil(P * d / 100)).
  int Count(int d) const;
};

/// Parses "top-k:K" or "top-pct:P"; throws InputError naming the text and the accepted forms.
FeatureSelector ParseFeatureSelector(const std::string& selector);

/// Indices of the most important features, in decreasing importance (ties: lower index
/// first), as many as `selector` ("top-k:K" | "top-pct:P") keeps. Throws InputError on a
/// malformed selector, K > d, or an empty or non-finite importance vector.
std::vector<int> TopFeatures(const Vec& importance, const std::string& selector);

}  // namespace advshield::forest
