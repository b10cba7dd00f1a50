// Random forest fitting and prediction (algorithm in docs/forest.md).
//
// Fitting: every feature column is ranked once (equal values share a rank). A node's
// candidate feature is sorted by (rank, local index) keys with an LSD radix sort over the
// node's rank range (std::sort for small nodes), then scanned left to right for the split
// position with the lowest weighted Gini impurity of the two children. Thresholds are the
// midpoint of the two adjacent distinct values, as in scikit-learn.
#include "advshield/forest/forest.h"

#include <algorithm>
#include <bit>
#include <cfloat>
#include <cmath>
#include <limits>
#include <numeric>

#include "advshield/core/error.h"
#include "advshield/core/parallel.h"
#include "advshield/core/rng.h"

namespace advshield::forest {

ClassWeight ParseClassWeight(const std::string& text) {
  if (text == "none" || text == "uniform") return ClassWeight::kUniform;
  if (text == "balanced") return ClassWeight::kBalanced;
  ThrowInput("class weight '{}' is unknown; use none or balanced", text);
}

namespace {

using Node = RandomForest::Node;

// Ranked copy of the training matrix shared by every tree.
struct Presorted {
  int64_t n = 0;
  int d = 0;
  std::vector<uint32_t> rank;               // d x n, column f at rank[f * n]
  std::vector<std::vector<double>> values;  // distinct values of each feature, ascending
};

Presorted Presort(const RowMat& X, int threads) {
  Presorted p;
  p.n = X.rows();
  p.d = static_cast<int>(X.cols());
  p.rank.resize(static_cast<size_t>(p.n) * p.d);
  p.values.resize(p.d);
  ParallelFor(p.d, threads, [&](int, int64_t f) {
    std::vector<std::pair<double, uint32_t>> col(p.n);
    for (int64_t i = 0; i < p.n; ++i) col[i] = {X(i, f), static_cast<uint32_t>(i)};
    std::sort(col.begin(), col.end());
    uint32_t* rk = p.rank.data() + static_cast<size_t>(f) * p.n;
    std::vector<double>& vals = p.values[f];
    for (int64_t i = 0; i < p.n; ++i) {
      if (i == 0 || col[i].first != col[i - 1].first) vals.push_back(col[i].first);
      rk[col[i].second] = static_cast<uint32_t>(vals.size() - 1);
    }
  });
  return p;
}

// One fitted tree with tree-local node and leaf indices.
struct Tree {
  std::vector<Node> nodes;
  std::vector<double> leaf_value;  // leaves x K
  std::vector<double> importance;  // d, normalised to sum 1 (or all 0 if no split)
};

// Reusable per-worker buffers.
struct Workspace {
  std::vector<double> weight;     // n: bootstrap count x class weight of each sample
  std::vector<uint32_t> samples;  // in-bag sample ids, partitioned by node
  std::vector<uint32_t> samples_tmp;
  std::vector<double> lw, lw1;  // node-local weight, weight if class 1 (K = 2)
  std::vector<int32_t> ly;      // node-local class
  std::vector<uint64_t> keys, best_keys, tmp;
  std::vector<double> total, left, best_left;
  std::vector<int> features;
  std::vector<uint32_t> hist;
  struct Item {
    int64_t start, end;
    int depth;
    int32_t parent;
    bool is_left;
  };
  std::vector<Item> stack;
};

constexpr uint64_t kIdMask = 0xFFFFFFFFULL;
constexpr int kRadixBits = 11;
constexpr int kSmallSort = 64;

// Sorts keys[0, m) by their high 32 bits (ranks in [lo, hi]); stable LSD radix sort for
// large m. The low 32 bits (node-local indices) ride along; the order within equal ranks does not
// influence any result.
void SortKeys(Workspace& w, int64_t m, uint32_t lo, uint32_t hi) {
  uint64_t* a = w.keys.data();
  if (m <= kSmallSort) {
    std::sort(a, a + m);
    return;
  }
  const int bits = std::bit_width(hi - lo);
  const int passes = (bits + kRadixBits - 1) / kRadixBits;
  uint64_t* src = a;
  uint64_t* dst = w.tmp.data();
  const int digit_bits = (bits + passes - 1) / passes;
  const uint32_t mask = (1u << digit_bits) - 1;
  for (int pass = 0; pass < passes; ++pass) {
    const int shift = pass * digit_bits;
    uint32_t* h = w.hist.data();
    std::fill(h, h + mask + 2, 0u);
    for (int64_t i = 0; i < m; ++i) ++h[((static_cast<uint32_t>(src[i] >> 32) - lo) >> shift & mask) + 1];
    for (uint32_t b = 0; b <= mask; ++b) h[b + 1] += h[b];
    for (int64_t i = 0; i < m; ++i) dst[h[(static_cast<uint32_t>(src[i] >> 32) - lo) >> shift & mask]++] = src[i];
    std::swap(src, dst);
  }
  if (src != a) std::swap(w.keys, w.tmp);
}

double Gini(const double* counts, int K, double total) {
  double s = 0.0;
  for (int k = 0; k < K; ++k) {
    const double p = counts[k] / total;
    s += p * p;
  }
  return 1.0 - s;
}

// Best split position of one sorted feature: keys[0, m) are (rank << 32 | local index),
// lw/ly/lw1 the node-local weights and classes. Updates best_* when a candidate beats
// best_proxy (strictly) and returns whether it did. kTwo: K = 2 fast path.
template <bool kTwo>
bool ScanSplits(const uint64_t* keys, int64_t m, int min_leaf, const double* lw, const int32_t* ly, const double* lw1,
                const double* total, int K, double W, double* left, double& best_proxy, int64_t& best_pos,
                double* best_left) {
  bool improved = false;
  const int64_t last = m - min_leaf;  // split positions p + 1 in [min_leaf, m - min_leaf]
  double wl = 0.0;
  if constexpr (kTwo) {
    const double t0 = total[0], t1 = total[1];
    double l1 = 0.0;
    for (int64_t p = 0; p < last; ++p) {
      const uint32_t j = static_cast<uint32_t>(keys[p] & kIdMask);
      wl += lw[j];
      l1 += lw1[j];
      if (p + 1 < min_leaf || (keys[p] >> 32) == (keys[p + 1] >> 32)) continue;
      const double l0 = wl - l1, r0 = t0 - l0, r1 = t1 - l1;
      const double proxy = (l0 * l0 + l1 * l1) / wl + (r0 * r0 + r1 * r1) / (W - wl);
      if (proxy > best_proxy) {
        best_proxy = proxy;
        best_pos = p + 1;
        best_left[0] = l0;
        best_left[1] = l1;
        improved = true;
      }
    }
  } else {
    std::fill(left, left + K, 0.0);
    for (int64_t p = 0; p < last; ++p) {
      const uint32_t j = static_cast<uint32_t>(keys[p] & kIdMask);
      left[ly[j]] += lw[j];
      wl += lw[j];
      if (p + 1 < min_leaf || (keys[p] >> 32) == (keys[p + 1] >> 32)) continue;
      double sl = 0.0, sr = 0.0;
      for (int k = 0; k < K; ++k) {
        const double cl = left[k], cr = total[k] - cl;
        sl += cl * cl;
        sr += cr * cr;
      }
      const double proxy = sl / wl + sr / (W - wl);
      if (proxy > best_proxy) {
        best_proxy = proxy;
        best_pos = p + 1;
        std::copy(left, left + K, best_left);
        improved = true;
      }
    }
  }
  return improved;
}

struct TreeParams {
  int K;
  int max_depth;  // 0 = unlimited
  int min_split;
  int min_leaf;
  int max_features;
  bool bootstrap;
};

Tree FitTree(const Presorted& ps, std::span<const int> y, std::span<const double> class_weight, const TreeParams& tp,
             uint64_t seed, Workspace& w) {
  const int64_t n = ps.n;
  const int d = ps.d;
  const int K = tp.K;
  Rng rng(seed);

  // bootstrap counts become sample weights; only samples with weight > 0 take part
  w.weight.assign(n, 0.0);
  if (tp.bootstrap) {
    for (int64_t i = 0; i < n; ++i) w.weight[rng.Below(n)] += 1.0;
  } else {
    std::fill(w.weight.begin(), w.weight.end(), 1.0);
  }
  w.samples.clear();
  for (int64_t i = 0; i < n; ++i) {
    if (w.weight[i] > 0.0) {
      w.weight[i] *= class_weight[y[i]];
      w.samples.push_back(static_cast<uint32_t>(i));
    }
  }
  const int64_t m_root = static_cast<int64_t>(w.samples.size());
  w.samples_tmp.resize(m_root);
  w.lw.resize(m_root);
  w.lw1.resize(m_root);
  w.ly.resize(m_root);
  w.keys.resize(m_root);
  w.best_keys.resize(m_root);
  w.tmp.resize(m_root);
  w.total.assign(K, 0.0);
  w.left.assign(K, 0.0);
  w.best_left.assign(K, 0.0);
  w.features.resize(d);
  std::iota(w.features.begin(), w.features.end(), 0);
  w.hist.resize((1u << kRadixBits) + 1);

  Tree tree;
  tree.importance.assign(d, 0.0);
  w.stack.clear();
  w.stack.push_back({0, m_root, 0, -1, false});
  const double* sw = w.weight.data();
  const int* yy = y.data();

  while (!w.stack.empty()) {
    const Workspace::Item item = w.stack.back();
    w.stack.pop_back();
    const int32_t id = static_cast<int32_t>(tree.nodes.size());
    tree.nodes.emplace_back();
    if (item.parent >= 0) {
      if (item.is_left) {
        ADVSHIELD_CHECK(id == item.parent + 1, "the left child must follow its parent");
      } else {
        tree.nodes[item.parent].child = id;
      }
    }
    const int64_t start = item.start, end = item.end, m = end - start;
    uint32_t* samples = w.samples.data() + start;

    // node-local copies of weights and classes; class totals and impurity
    std::fill(w.total.begin(), w.total.end(), 0.0);
    for (int64_t s = 0; s < m; ++s) {
      const uint32_t sid = samples[s];
      const int c = yy[sid];
      w.lw[s] = sw[sid];
      w.ly[s] = c;
      w.lw1[s] = c == 1 ? sw[sid] : 0.0;
      w.total[c] += sw[sid];
    }
    double W = 0.0;
    for (int k = 0; k < K; ++k) W += w.total[k];
    const double impurity = Gini(w.total.data(), K, W);

    bool is_leaf = (tp.max_depth > 0 && item.depth >= tp.max_depth) || m < tp.min_split ||
                   m < 2 * static_cast<int64_t>(tp.min_leaf) || impurity <= DBL_EPSILON;

    // best split over max_features features drawn without replacement
    int best_feature = -1;
    int64_t best_pos = 0;
    uint32_t best_lo = 0, best_hi = 0;
    if (!is_leaf) {
      double best_proxy = -std::numeric_limits<double>::infinity();
      // as scikit-learn: constant features count towards max_features, but drawing goes on
      // until at least one non-constant feature has been examined
      int non_constant = 0;
      for (int j = 0; j < d && (j < tp.max_features || non_constant == 0); ++j) {
        const int r = j + static_cast<int>(rng.Below(static_cast<uint64_t>(d - j)));
        std::swap(w.features[j], w.features[r]);
        const int f = w.features[j];
        const uint32_t* rk = ps.rank.data() + static_cast<size_t>(f) * n;
        uint32_t lo = std::numeric_limits<uint32_t>::max(), hi = 0;
        uint64_t* keys = w.keys.data();
        for (int64_t s = 0; s < m; ++s) {
          const uint32_t sid = samples[s];
          const uint32_t rv = rk[sid];
          lo = std::min(lo, rv);
          hi = std::max(hi, rv);
          keys[s] = (static_cast<uint64_t>(rv) << 32) | static_cast<uint64_t>(s);
        }
        if (lo == hi) continue;  // constant in this node: no split possible
        ++non_constant;
        SortKeys(w, m, lo, hi);
        keys = w.keys.data();

        const bool improved =
            K == 2 ? ScanSplits<true>(keys, m, tp.min_leaf, w.lw.data(), w.ly.data(), w.lw1.data(), w.total.data(), K,
                                      W, w.left.data(), best_proxy, best_pos, w.best_left.data())
                   : ScanSplits<false>(keys, m, tp.min_leaf, w.lw.data(), w.ly.data(), w.lw1.data(), w.total.data(), K,
                                       W, w.left.data(), best_proxy, best_pos, w.best_left.data());
        if (improved) {
          best_feature = f;
          best_lo = static_cast<uint32_t>(keys[best_pos - 1] >> 32);
          best_hi = static_cast<uint32_t>(keys[best_pos] >> 32);
          std::swap(w.keys, w.best_keys);  // keep this feature's order for the partition
        }
      }
      if (best_feature < 0) is_leaf = true;
    }

    if (is_leaf) {
      Node& node = tree.nodes[id];
      node.feature = -1;
      node.child = static_cast<int32_t>(tree.leaf_value.size() / K);
      for (int k = 0; k < K; ++k) tree.leaf_value.push_back(w.total[k] / W);
      continue;
    }

    // split: the best feature's sorted order puts the left child first
    const std::vector<double>& vals = ps.values[best_feature];
    const double a = vals[best_lo], b = vals[best_hi];
    double threshold = a / 2.0 + b / 2.0;
    if (threshold == b || !std::isfinite(threshold)) threshold = a;
    Node& node = tree.nodes[id];
    node.feature = best_feature;
    node.threshold = threshold;
    for (int64_t s = 0; s < m; ++s) w.samples_tmp[s] = samples[w.best_keys[s] & kIdMask];
    std::copy(w.samples_tmp.begin(), w.samples_tmp.begin() + m, samples);

    double wl = 0.0;
    for (int k = 0; k < K; ++k) wl += w.best_left[k];
    const double wr = W - wl;
    for (int k = 0; k < K; ++k) w.left[k] = w.total[k] - w.best_left[k];
    const double gl = Gini(w.best_left.data(), K, wl), gr = Gini(w.left.data(), K, wr);
    tree.importance[best_feature] += W * impurity - wl * gl - wr * gr;

    w.stack.push_back({start + best_pos, end, item.depth + 1, id, false});
    w.stack.push_back({start, start + best_pos, item.depth + 1, id, true});
  }

  const double sum = std::accumulate(tree.importance.begin(), tree.importance.end(), 0.0);
  if (sum > 0.0) {
    for (double& v : tree.importance) v /= sum;
  }
  return tree;
}

void CheckOptions(const ForestOptions& o, int d) {
  if (o.n_trees < 1) ThrowInput("forest n_trees = {} must be at least 1", o.n_trees);
  if (o.max_depth < 0)
    ThrowInput("forest max_depth = {} is negative; use 0 (unlimited) or a positive depth", o.max_depth);
  if (o.min_samples_split < 2) ThrowInput("forest min_samples_split = {} must be at least 2", o.min_samples_split);
  if (o.min_samples_leaf < 1) ThrowInput("forest min_samples_leaf = {} must be at least 1", o.min_samples_leaf);
  if (o.max_features < -1 || o.max_features > d) {
    ThrowInput("forest max_features = {} is out of range; use -1 (sqrt of d), 0 (all) or 1..{}", o.max_features, d);
  }
  if (o.n_classes < 0) ThrowInput("forest n_classes = {} is negative; use 0 (max label + 1) or K >= 1", o.n_classes);
  if (o.threads < 0) ThrowInput("forest threads = {} is negative; use 0 (all cores) or a positive count", o.threads);
}

}  // namespace

RandomForest RandomForest::Fit(const RowMat& X, std::span<const int> y, const ForestOptions& options, uint64_t seed) {
  const int64_t n = X.rows();
  const int d = static_cast<int>(X.cols());
  if (n == 0) ThrowInput("forest training set is empty; need at least one sample");
  if (d == 0) ThrowInput("forest training set has 0 features; need at least one column");
  if (n >= (int64_t{1} << 31)) ThrowInput("forest training set has {} samples; at most 2^31 - 1 are supported", n);
  if (static_cast<int64_t>(y.size()) != n) {
    ThrowInput("forest labels: {} labels for {} samples; pass one label per row of X", y.size(), n);
  }
  CheckOptions(options, d);
  if (!X.allFinite()) ThrowInput("forest training set contains NaN or infinite values; clean the data first");
  int max_label = -1;
  for (int64_t i = 0; i < n; ++i) {
    if (y[i] < 0) ThrowInput("forest label {} of sample {} is negative; labels are classes 0..K-1", y[i], i);
    max_label = std::max(max_label, y[i]);
  }
  const int K = options.n_classes > 0 ? options.n_classes : max_label + 1;
  if (max_label >= K) ThrowInput("forest label {} is not below n_classes = {}", max_label, K);

  // class weights
  std::vector<double> class_weight(K, 1.0);
  if (options.class_weight == ClassWeight::kBalanced) {
    std::vector<int64_t> count(K, 0);
    for (int64_t i = 0; i < n; ++i) ++count[y[i]];
    for (int k = 0; k < K; ++k) {
      if (count[k] > 0) class_weight[k] = static_cast<double>(n) / (static_cast<double>(K) * count[k]);
    }
  }

  TreeParams tp;
  tp.K = K;
  tp.max_depth = options.max_depth;
  tp.min_split = options.min_samples_split;
  tp.min_leaf = options.min_samples_leaf;
  tp.max_features = options.max_features == 0  ? d
                    : options.max_features < 0 ? std::max(1, static_cast<int>(std::sqrt(static_cast<double>(d))))
                                               : options.max_features;
  tp.bootstrap = options.bootstrap;

  const int threads = ResolveThreads(options.threads);
  const Presorted ps = Presort(X, threads);
  std::vector<Tree> trees(options.n_trees);
  std::vector<Workspace> work(threads);
  ParallelFor(options.n_trees, threads, [&](int worker, int64_t t) {
    trees[t] = FitTree(ps, y, class_weight, tp, StreamSeed(seed, static_cast<uint64_t>(t)), work[worker]);
  });

  // flatten
  RandomForest rf;
  rf.n_features_ = d;
  rf.n_classes_ = K;
  rf.options_ = options;
  rf.options_.n_classes = K;
  int64_t total_nodes = 0, total_leaves = 0;
  for (const Tree& t : trees) {
    total_nodes += static_cast<int64_t>(t.nodes.size());
    total_leaves += static_cast<int64_t>(t.leaf_value.size()) / K;
  }
  if (total_nodes >= (int64_t{1} << 31))
    ThrowInput("forest has {} nodes; at most 2^31 - 1 are supported, reduce n_trees or max_depth", total_nodes);
  rf.nodes_.reserve(total_nodes);
  rf.leaf_value_.reserve(total_leaves * K);
  rf.importances_ = Vec::Zero(d);
  int splitting_trees = 0;
  for (const Tree& t : trees) {
    const int32_t node_offset = static_cast<int32_t>(rf.nodes_.size());
    const int32_t leaf_offset = static_cast<int32_t>(rf.leaf_value_.size() / K);
    rf.tree_root_.push_back(node_offset);
    for (Node node : t.nodes) {
      node.child += node.feature >= 0 ? node_offset : leaf_offset;
      rf.nodes_.push_back(node);
    }
    rf.leaf_value_.insert(rf.leaf_value_.end(), t.leaf_value.begin(), t.leaf_value.end());
    if (t.nodes.size() > 1) {
      ++splitting_trees;
      for (int f = 0; f < d; ++f) rf.importances_[f] += t.importance[f];
    }
  }
  const double sum = rf.importances_.sum();
  if (splitting_trees > 0 && sum > 0.0) rf.importances_ /= sum;
  return rf;
}

void RandomForest::PredictProba(std::span<const double> x, std::span<double> proba) const {
  if (static_cast<int>(x.size()) != n_features_) {
    ThrowInput("forest input has {} features but the forest was trained on {}", x.size(), n_features_);
  }
  if (static_cast<int>(proba.size()) != n_classes_) {
    ThrowInput("forest output has room for {} classes but the forest has {}", proba.size(), n_classes_);
  }
  const int K = n_classes_;
  std::fill(proba.begin(), proba.end(), 0.0);
  const Node* nodes = nodes_.data();
  const double* xs = x.data();
  const int32_t* roots = tree_root_.data();
  const int T = static_cast<int>(tree_root_.size());
  auto add_leaf = [&](int32_t leaf) {
    const double* v = leaf_value_.data() + static_cast<size_t>(leaf) * K;
    for (int k = 0; k < K; ++k) proba[k] += v[k];
  };
  // walk kLanes trees in lockstep: their independent cache misses overlap (one call touches
  // every tree once, so trees are rarely in cache)
  constexpr int kLanes = 8;
  int t = 0;
  for (; t + kLanes <= T; t += kLanes) {
    int32_t at[kLanes];
    for (int g = 0; g < kLanes; ++g) at[g] = roots[t + g];
    bool active = true;
    while (active) {
      active = false;
      for (int g = 0; g < kLanes; ++g) {
        const Node& node = nodes[at[g]];
        if (node.feature >= 0) {
          at[g] = xs[node.feature] <= node.threshold ? at[g] + 1 : node.child;
          active = true;
        }
      }
    }
    for (int g = 0; g < kLanes; ++g) add_leaf(nodes[at[g]].child);
  }
  for (; t < T; ++t) {
    int32_t i = roots[t];
    while (nodes[i].feature >= 0) i = xs[nodes[i].feature] <= nodes[i].threshold ? i + 1 : nodes[i].child;
    add_leaf(nodes[i].child);
  }
  const double scale = 1.0 / static_cast<double>(T);
  for (double& p : proba) p *= scale;
}

RowMat RandomForest::PredictProba(const RowMat& X, int threads) const {
  if (X.cols() != n_features_) {
    ThrowInput("forest input has {} features (columns) but the forest was trained on {}", X.cols(), n_features_);
  }
  const int K = n_classes_, T = NumTrees(), d = n_features_;
  RowMat out = RowMat::Zero(X.rows(), K);
  // blocks of rows walk one tree after the other, so each tree stays in cache for the block;
  // a plain branchy walk lets the branch predictor run ahead (faster here than lockstep walks)
  constexpr int64_t kBlock = 256;
  const int64_t blocks = (X.rows() + kBlock - 1) / kBlock;
  const Node* nodes = nodes_.data();
  ParallelFor(blocks, threads, [&](int, int64_t b) {
    const int64_t begin = b * kBlock, end = std::min<int64_t>(X.rows(), begin + kBlock);
    for (int t = 0; t < T; ++t) {
      const int32_t root = tree_root_[t];
      for (int64_t r = begin; r < end; ++r) {
        const double* xs = X.data() + r * d;
        int32_t i = root;
        int32_t f = nodes[i].feature;
        while (f >= 0) {
          if (xs[f] <= nodes[i].threshold) {
            ++i;
          } else {
            i = nodes[i].child;
          }
          f = nodes[i].feature;
        }
        const double* v = leaf_value_.data() + static_cast<size_t>(nodes[i].child) * K;
        double* o = out.data() + r * K;
        for (int k = 0; k < K; ++k) o[k] += v[k];
      }
    }
    out.middleRows(begin, end - begin) *= 1.0 / static_cast<double>(T);  // as in the single-row path
  });
  return out;
}

std::vector<int> RandomForest::Predict(const RowMat& X, int threads) const {
  const RowMat p = PredictProba(X, threads);
  std::vector<int> out(p.rows());
  for (int64_t i = 0; i < p.rows(); ++i) {
    Eigen::Index k;
    p.row(i).maxCoeff(&k);  // first maximum
    out[i] = static_cast<int>(k);
  }
  return out;
}

int64_t RandomForest::NumSplits() const {
  return std::count_if(nodes_.begin(), nodes_.end(), [](const Node& n) { return n.feature >= 0; });
}

int RandomForest::MaxDepth() const {
  // children always come after their parent, so one forward pass assigns every depth
  std::vector<int> depth(nodes_.size(), 0);
  int best = 0;
  for (size_t i = 0; i < nodes_.size(); ++i) {
    best = std::max(best, depth[i]);
    if (nodes_[i].feature >= 0) {
      depth[i + 1] = depth[i] + 1;
      depth[nodes_[i].child] = depth[i] + 1;
    }
  }
  return best;
}

}  // namespace advshield::forest
