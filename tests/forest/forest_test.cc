#include "advshield/forest/forest.h"

#include <gtest/gtest.h>

#include <cmath>

#include "advshield/core/error.h"
#include "advshield/core/rng.h"

namespace advshield::forest {
namespace {

// n x d uniform points in [-1, 1]^d.
RowMat UniformPoints(int64_t n, int d, uint64_t seed) {
  Rng rng(seed);
  RowMat X(n, d);
  for (int64_t i = 0; i < n; ++i)
    for (int j = 0; j < d; ++j) X(i, j) = rng.Uniform(-1.0, 1.0);
  return X;
}

// Noisy linear labels: y = [a . x + N(0, 0.3) > 0].
std::vector<int> LinearLabels(const RowMat& X, const std::vector<double>& a, uint64_t seed) {
  Rng rng(seed);
  std::vector<int> y(X.rows());
  for (int64_t i = 0; i < X.rows(); ++i) {
    double s = 0.3 * rng.Normal();
    for (int j = 0; j < X.cols(); ++j) s += a[j] * X(i, j);
    y[i] = s > 0.0 ? 1 : 0;
  }
  return y;
}

double Accuracy(const std::vector<int>& pred, const std::vector<int>& y) {
  int64_t ok = 0;
  for (size_t i = 0; i < y.size(); ++i) ok += pred[i] == y[i];
  return static_cast<double>(ok) / static_cast<double>(y.size());
}

TEST(RandomForest, SingleStumpFindsTheMidpointThresholdAndGiniDecrease) {
  // x0 = 1..7 with labels 0 0 1 0 1 1 1; x1 is constant. Candidate root splits (weighted
  // child Gini n_l*G_l + n_r*G_r): 1.5 -> 2.667, 2.5 -> 1.6, 3.5 -> 2.833, 4.5 -> 1.5,
  // 5.5 -> 2.4, 6.5 -> 3.0; the best threshold is the midpoint 4.5.
  RowMat X(7, 2);
  for (int i = 0; i < 7; ++i) X.row(i) << i + 1.0, 5.0;
  const std::vector<int> y = {0, 0, 1, 0, 1, 1, 1};
  ForestOptions o;
  o.n_trees = 1;
  o.bootstrap = false;
  o.max_features = 0;
  o.max_depth = 1;
  const RandomForest rf = RandomForest::Fit(X, y, o, 3);
  ASSERT_EQ(rf.NumNodes(), 3);
  EXPECT_EQ(rf.MaxDepth(), 1);
  double p[2];
  const double left[2] = {4.5, 0.0}, right[2] = {4.6, 0.0};
  rf.PredictProba(left, p);
  EXPECT_DOUBLE_EQ(p[0], 0.75);  // left child: 0 0 1 0
  EXPECT_DOUBLE_EQ(p[1], 0.25);
  rf.PredictProba(right, p);
  EXPECT_DOUBLE_EQ(p[0], 0.0);  // right child: 1 1 1
  EXPECT_DOUBLE_EQ(p[1], 1.0);
  // all impurity decrease is on feature 0 (the constant feature can never split)
  EXPECT_DOUBLE_EQ(rf.FeatureImportances()[0], 1.0);
  EXPECT_DOUBLE_EQ(rf.FeatureImportances()[1], 0.0);
  EXPECT_EQ(rf.NumFeatures(), 2);
  EXPECT_EQ(rf.NumClasses(), 2);
}

TEST(RandomForest, ImportanceIsTheNormalisedWeightedGiniDecrease) {
  // Classes 0, 1 (3 samples each) and 2 (6 samples). x0 separates class 2 from the rest,
  // x1 separates class 1 from the rest, x2 is constant. Root: G = 1 - (1/16 + 1/16 + 1/4)
  // = 0.625; splitting x0 leaves children 6*0.5 + 6*0 = 3 (x1 would leave 9*(4/9) = 4), so
  // the decrease is 12*0.625 - 3 = 4.5. The left child {0, 1} splits on x1 with decrease
  // 6*0.5 = 3. Importances: x0 = 4.5/7.5 = 0.6, x1 = 0.4, x2 = 0.
  RowMat X(12, 3);
  X << 0.0, 0.0, 7,                                                                        //
      0.2, 0.2, 7,                                                                         //
      0.4, 0.4, 7,                                                                         // class 0
      0.1, 1.0, 7,                                                                         //
      0.3, 1.1, 7,                                                                         //
      0.5, 1.2, 7,                                                                         // class 1
      1.0, 0.05, 7, 1.1, 0.15, 7, 1.2, 0.25, 7, 1.3, 0.35, 7, 1.4, 0.45, 7, 1.5, 0.55, 7;  // class 2
  const std::vector<int> y = {0, 0, 0, 1, 1, 1, 2, 2, 2, 2, 2, 2};
  ForestOptions o;
  o.n_trees = 1;
  o.bootstrap = false;
  o.max_features = 0;
  const RandomForest rf = RandomForest::Fit(X, y, o, 1);
  EXPECT_EQ(rf.NumClasses(), 3);
  EXPECT_EQ(rf.NumNodes(), 5);
  EXPECT_NEAR(rf.FeatureImportances()[0], 0.6, 1e-15);
  EXPECT_NEAR(rf.FeatureImportances()[1], 0.4, 1e-15);
  EXPECT_EQ(rf.FeatureImportances()[2], 0.0);
  // thresholds are midpoints: x0 <= 0.75 (root, exact in binary), x1 <= ~0.7 (left child)
  double p[3];
  const double a[3] = {0.75, 0.69, 0}, b[3] = {0.75, 0.71, 0}, c[3] = {0.76, 0.0, 0};
  rf.PredictProba(a, p);
  EXPECT_EQ(p[0], 1.0);
  rf.PredictProba(b, p);
  EXPECT_EQ(p[1], 1.0);
  rf.PredictProba(c, p);
  EXPECT_EQ(p[2], 1.0);
}

TEST(RandomForest, FullyGrownTreeFitsSeparableDataPerfectly) {
  // XOR of signs: not linearly separable, but a full tree without bootstrap is exact on
  // distinct training points, and its leaves are pure.
  const RowMat X = UniformPoints(400, 3, 11);
  std::vector<int> y(X.rows());
  for (int64_t i = 0; i < X.rows(); ++i) y[i] = (X(i, 0) > 0) != (X(i, 1) > 0) ? 1 : 0;
  ForestOptions o;
  o.n_trees = 1;
  o.bootstrap = false;
  o.max_features = 0;
  o.max_depth = 0;
  const RandomForest tree = RandomForest::Fit(X, y, o, 5);
  const RowMat p = tree.PredictProba(X);
  for (int64_t i = 0; i < X.rows(); ++i) {
    ASSERT_EQ(p(i, y[i]), 1.0) << "sample " << i;
  }

  // a default bootstrap forest also classifies its training set correctly
  const RandomForest rf = RandomForest::Fit(X, y, ForestOptions{}, 5);
  EXPECT_EQ(Accuracy(rf.Predict(X), y), 1.0);
}

TEST(RandomForest, KeepsDrawingFeaturesWhileAllDrawnAreConstant) {
  // Only feature 2 varies; with max_features = 1 a splitter that stopped after one draw
  // would leave most roots unsplit. scikit-learn's rule keeps drawing until a non-constant
  // feature is examined, so every tree separates the classes at x2 <= 0.5.
  RowMat X(40, 4);
  std::vector<int> y(40);
  for (int i = 0; i < 40; ++i) {
    X.row(i) << 1.0, -2.0, i < 20 ? 0.0 : 1.0, 3.0;
    y[i] = i < 20 ? 0 : 1;
  }
  ForestOptions o;
  o.n_trees = 20;
  o.max_features = 1;
  o.bootstrap = false;
  const RandomForest rf = RandomForest::Fit(X, y, o, 4);
  EXPECT_EQ(rf.NumNodes(), 20 * 3);
  EXPECT_EQ(rf.FeatureImportances()[2], 1.0);
  double p[2];
  const double a[4] = {0, 0, 0.5, 0}, b[4] = {0, 0, 0.5000001, 0};
  rf.PredictProba(a, p);
  EXPECT_EQ(p[0], 1.0);
  rf.PredictProba(b, p);
  EXPECT_EQ(p[1], 1.0);
}

TEST(RandomForest, ProbabilitiesSumToOneAndPredictIsTheArgmax) {
  const RowMat X = UniformPoints(600, 5, 2);
  std::vector<int> y(X.rows());
  for (int64_t i = 0; i < X.rows(); ++i) y[i] = X(i, 0) + 0.5 * X(i, 1) > 0.3 ? 2 : (X(i, 2) > 0 ? 1 : 0);
  ForestOptions o;
  o.n_trees = 25;
  o.min_samples_leaf = 3;
  const RandomForest rf = RandomForest::Fit(X, y, o, 9);
  const RowMat Xt = UniformPoints(300, 5, 3);
  const RowMat p = rf.PredictProba(Xt);
  const std::vector<int> c = rf.Predict(Xt);
  ASSERT_EQ(p.cols(), 3);
  for (int64_t i = 0; i < p.rows(); ++i) {
    EXPECT_NEAR(p.row(i).sum(), 1.0, 1e-12);
    EXPECT_GE(p.row(i).minCoeff(), 0.0);
    EXPECT_EQ(p(i, c[i]), p.row(i).maxCoeff());
  }
  EXPECT_NEAR(rf.FeatureImportances().sum(), 1.0, 1e-12);
  EXPECT_GE(rf.FeatureImportances().minCoeff(), 0.0);
  // the batched path (rows in lockstep, 2 threads) gives bit-identical rows
  const RowMat p2 = rf.PredictProba(Xt, 2);
  double one[3];
  for (int64_t i = 0; i < Xt.rows(); ++i) {
    rf.PredictProba(std::span<const double>(Xt.row(i).data(), 5), one);
    for (int k = 0; k < 3; ++k) ASSERT_EQ(one[k], p2(i, k)) << i;
  }
}

TEST(RandomForest, DeterministicForASeedAndIndependentOfThreads) {
  const RowMat X = UniformPoints(2000, 6, 4);
  const std::vector<int> y = LinearLabels(X, {2, -1, 0.5, 0, 0, 1}, 5);
  ForestOptions o;
  o.n_trees = 20;
  const RandomForest a = RandomForest::Fit(X, y, o, 77);
  const RandomForest b = RandomForest::Fit(X, y, o, 77);
  o.threads = 2;
  const RandomForest c = RandomForest::Fit(X, y, o, 77);
  const RandomForest other = RandomForest::Fit(X, y, o, 78);
  const RowMat Xt = UniformPoints(500, 6, 6);
  const RowMat pa = a.PredictProba(Xt), pb = b.PredictProba(Xt), pc = c.PredictProba(Xt, 2);
  EXPECT_EQ(a.NumNodes(), b.NumNodes());
  EXPECT_EQ(a.NumNodes(), c.NumNodes());
  EXPECT_TRUE((pa.array() == pb.array()).all());
  EXPECT_TRUE((pa.array() == pc.array()).all());
  EXPECT_TRUE((a.FeatureImportances().array() == c.FeatureImportances().array()).all());
  EXPECT_FALSE((a.FeatureImportances().array() == other.FeatureImportances().array()).all());
}

TEST(RandomForest, RespectsDepthLimitAndLeafSize) {
  const RowMat X = UniformPoints(1000, 4, 8);
  const std::vector<int> y = LinearLabels(X, {1, 1, 1, 1}, 9);
  ForestOptions o;
  o.n_trees = 5;
  o.max_depth = 3;
  const RandomForest shallow = RandomForest::Fit(X, y, o, 1);
  EXPECT_EQ(shallow.MaxDepth(), 3);
  EXPECT_LE(shallow.NumLeaves(), 5 * 8);
  // min_samples_leaf = n/2 - 1 on 1000 distinct points without bootstrap: at most 2 leaves
  o.max_depth = 0;
  o.bootstrap = false;
  o.min_samples_leaf = 499;
  const RandomForest big_leaves = RandomForest::Fit(X, y, o, 1);
  EXPECT_LE(big_leaves.NumLeaves(), 5 * 2);
  o.min_samples_leaf = 501;  // no split can keep 501 on each side
  EXPECT_EQ(RandomForest::Fit(X, y, o, 1).NumNodes(), 5);
}

TEST(RandomForest, BalancedClassWeightsRaiseMinorityRecall) {
  // 5% positives in an overlapping region: balanced weights make the forest call more of
  // them unsafe than the unweighted one.
  const RowMat X = UniformPoints(3000, 2, 21);
  Rng rng(22);
  std::vector<int> y(X.rows());
  for (int64_t i = 0; i < X.rows(); ++i) y[i] = X(i, 0) > 0.6 && rng.Uniform() < 0.4 ? 1 : 0;
  ForestOptions o;
  o.n_trees = 30;
  o.min_samples_leaf = 20;
  const RandomForest plain = RandomForest::Fit(X, y, o, 3);
  o.class_weight = ClassWeight::kBalanced;
  const RandomForest balanced = RandomForest::Fit(X, y, o, 3);
  const auto pp = plain.Predict(X), pb = balanced.Predict(X);
  int64_t plain_pos = 0, bal_pos = 0;
  for (size_t i = 0; i < y.size(); ++i) {
    plain_pos += pp[i];
    bal_pos += pb[i];
  }
  EXPECT_GT(bal_pos, 2 * plain_pos + 50);
  EXPECT_EQ(ParseClassWeight("balanced"), ClassWeight::kBalanced);
  EXPECT_THROW(ParseClassWeight("balanced_subsample"), InputError);
}

TEST(RandomForest, FixedClassCountKeepsUnseenClasses) {
  const RowMat X = UniformPoints(50, 2, 1);
  const std::vector<int> y(50, 0);  // only safe samples
  ForestOptions o;
  o.n_trees = 3;
  o.n_classes = 2;
  const RandomForest rf = RandomForest::Fit(X, y, o, 1);
  EXPECT_EQ(rf.NumClasses(), 2);
  EXPECT_EQ(rf.NumNodes(), 3);  // pure root: one leaf per tree
  double p[2];
  const double x[2] = {0.1, 0.2};
  rf.PredictProba(x, p);
  EXPECT_EQ(p[0], 1.0);
  EXPECT_EQ(p[1], 0.0);
  EXPECT_EQ(rf.FeatureImportances().sum(), 0.0);
}

TEST(RandomForest, BadInputIsAnInputError) {
  const RowMat X = UniformPoints(20, 3, 1);
  const std::vector<int> y(20, 1);
  ForestOptions o;
  EXPECT_THROW(RandomForest::Fit(X, std::span<const int>(y).first(19), o, 1), InputError);
  EXPECT_THROW(RandomForest::Fit(RowMat(0, 3), {}, o, 1), InputError);
  std::vector<int> neg = y;
  neg[4] = -1;
  EXPECT_THROW(RandomForest::Fit(X, neg, o, 1), InputError);
  RowMat nan = X;
  nan(3, 1) = std::nan("");
  EXPECT_THROW(RandomForest::Fit(nan, y, o, 1), InputError);
  auto bad = [&](auto mutate) {
    ForestOptions b;
    mutate(b);
    EXPECT_THROW(RandomForest::Fit(X, y, b, 1), InputError);
  };
  bad([](ForestOptions& b) { b.n_trees = 0; });
  bad([](ForestOptions& b) { b.max_depth = -1; });
  bad([](ForestOptions& b) { b.min_samples_split = 1; });
  bad([](ForestOptions& b) { b.min_samples_leaf = 0; });
  bad([](ForestOptions& b) { b.max_features = 4; });
  bad([](ForestOptions& b) { b.max_features = -2; });
  bad([](ForestOptions& b) { b.n_classes = 1; });  // label 1 >= n_classes
  bad([](ForestOptions& b) { b.threads = -1; });

  o.n_trees = 2;
  const RandomForest rf = RandomForest::Fit(X, y, o, 1);
  double p[1];
  const double x2[2] = {0, 0};
  try {
    rf.PredictProba(x2, p);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("2 features but the forest was trained on 3"), std::string::npos) << e.what();
  }
  EXPECT_THROW(rf.PredictProba(RowMat(4, 2)), InputError);
}

}  // namespace
}  // namespace advshield::forest
