// Agreement with scikit-learn's RandomForestClassifier (scripts/sklearn_importances.py).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>
#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>
#include <optional>

#include "../temp_dir.h"
#include "advshield/core/rng.h"
#include "advshield/forest/forest.h"

namespace advshield::forest {
namespace {

namespace fs = std::filesystem;

struct Dataset {
  RowMat X;
  std::vector<int> y;
};

// Uniform features in [-1, 1], values rounded to float32 (scikit-learn trains on float32,
// so both sides then see identical numbers); label = [a . x + N(0, 0.3^2) > 0]. The
// weights decrease, so the importances are clearly ranked; zero weights are pure noise.
// A positive `offset` makes class 1 rarer (label = [a . x + noise > offset]).
Dataset MakeLinear(int64_t n, const std::vector<double>& a, uint64_t seed, double offset = 0.0) {
  Rng rng(seed);
  const int d = static_cast<int>(a.size());
  Dataset ds{RowMat(n, d), std::vector<int>(n)};
  for (int64_t i = 0; i < n; ++i) {
    double s = 0.3 * rng.Normal();
    for (int j = 0; j < d; ++j) {
      ds.X(i, j) = static_cast<float>(rng.Uniform(-1.0, 1.0));
      s += a[j] * ds.X(i, j);
    }
    ds.y[i] = s > offset ? 1 : 0;
  }
  return ds;
}

void WriteCsv(const Dataset& ds, const std::string& path) {
  std::ofstream out(path);
  out.precision(17);
  for (int64_t i = 0; i < ds.X.rows(); ++i) {
    for (int j = 0; j < ds.X.cols(); ++j) out << ds.X(i, j) << ',';
    out << ds.y[i] << '\n';
  }
}

// Ranks with ties averaged (1-based).
std::vector<double> Ranks(const Vec& v) {
  const int n = static_cast<int>(v.size());
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) { return v[a] < v[b]; });
  std::vector<double> r(n);
  for (int i = 0; i < n;) {
    int j = i;
    while (j + 1 < n && v[order[j + 1]] == v[order[i]]) ++j;
    for (int k = i; k <= j; ++k) r[order[k]] = 0.5 * (i + j) + 1.0;
    i = j + 1;
  }
  return r;
}

double Spearman(const Vec& a, const Vec& b) {
  const std::vector<double> ra = Ranks(a), rb = Ranks(b);
  const Eigen::Map<const Vec> x(ra.data(), ra.size()), y(rb.data(), rb.size());
  const Vec xc = x.array() - x.mean(), yc = y.array() - y.mean();
  return xc.dot(yc) / std::sqrt(xc.squaredNorm() * yc.squaredNorm());
}

double Accuracy(const RandomForest& rf, const Dataset& ds) {
  const std::vector<int> p = rf.Predict(ds.X);
  int64_t ok = 0;
  for (size_t i = 0; i < p.size(); ++i) ok += p[i] == ds.y[i];
  return static_cast<double>(ok) / static_cast<double>(p.size());
}

class SklearnTest : public ::testing::Test {
 protected:
  // Runs the reference script; one JSON object per fit (line of output); nullopt (with
  // *skip set) if python3 or sklearn is missing.
  std::optional<std::vector<nlohmann::json>> RunSklearn(const Dataset& train, const Dataset& test,
                                                        const std::string& args, std::string* skip) {
    if (!fs::exists("/usr/bin/python3")) {
      *skip = "/usr/bin/python3 is not installed (scripts/setup.sh installs it)";
      return std::nullopt;
    }
    const std::string train_csv = (dir_ / "train.csv").string(), test_csv = (dir_ / "test.csv").string();
    WriteCsv(train, train_csv);
    WriteCsv(test, test_csv);
    const std::string cmd = std::string("/usr/bin/python3 ") + ADVSHIELD_SOURCE_DIR +
                            "/scripts/sklearn_importances.py " + train_csv + " --test " + test_csv + " " + args;
    FILE* p = popen(cmd.c_str(), "r");
    if (p == nullptr) {
      ADD_FAILURE() << "cannot run " << cmd;
      return std::nullopt;
    }
    std::string out;
    std::array<char, 4096> buf;
    size_t n;
    while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
    const int status = pclose(p);
    const int code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    if (code == 3) {
      *skip = "python3-sklearn is not installed (scripts/setup.sh installs it)";
      return std::nullopt;
    }
    if (code != 0) {
      ADD_FAILURE() << cmd << " exited with " << code << ": " << out;
      return std::nullopt;
    }
    std::vector<nlohmann::json> fits;
    size_t begin = 0;
    while (begin < out.size()) {
      size_t end = out.find('\n', begin);
      if (end == std::string::npos) end = out.size();
      if (end > begin) fits.push_back(nlohmann::json::parse(out.substr(begin, end - begin)));
      begin = end + 1;
    }
    return fits;
  }

  testing::ScopedTempDir tmp_{"forest_sklearn"};
  const fs::path& dir_ = tmp_.path();
};

TEST_F(SklearnTest, ImportancesRankLikeSklearnAndAccuracyIsComparable) {
  const std::vector<double> a = {4, 3, 2.2, 1.5, 1.0, 0.6, 0, 0};
  const Dataset train = MakeLinear(3000, a, 1), test = MakeLinear(2000, a, 2);
  std::string skip;
  const auto ref = RunSklearn(train, test, "--trees 100 --max-depth 50 --seed 0 --jobs 2", &skip);
  if (!ref) {
    if (!skip.empty()) GTEST_SKIP() << skip;
    return;
  }
  ASSERT_EQ(ref->size(), 1u);
  const std::vector<double> sk = (*ref)[0]["importances"].get<std::vector<double>>();
  const double sk_acc = (*ref)[0]["test_accuracy"].get<double>();
  ForestOptions o;
  o.threads = 2;
  const RandomForest rf = RandomForest::Fit(train.X, train.y, o, 123);
  const Vec ours = rf.FeatureImportances();
  const Vec theirs = Eigen::Map<const Vec>(sk.data(), sk.size());
  const double rho = Spearman(ours, theirs);
  const double acc = Accuracy(rf, test);
  std::cout << "importances ours   " << ours.transpose() << "\nimportances sklearn " << theirs.transpose()
            << "\nSpearman " << rho << ", test accuracy ours " << acc << " sklearn " << sk_acc << "\n";
  EXPECT_GE(rho, 0.9);
  // the informative features come first, in order of their weights
  EXPECT_EQ(TopFeatures(ours, "top-k:6"), (std::vector<int>{0, 1, 2, 3, 4, 5}));
  EXPECT_NEAR(acc, sk_acc, 0.03);
  EXPECT_LT((ours - theirs).cwiseAbs().maxCoeff(), 0.02);
}

TEST_F(SklearnTest, SingleTreeWithoutRandomnessMatchesSklearn) {
  // One tree, no bootstrap, every feature tried: CART is deterministic up to exact ties
  // between features (which scikit-learn breaks by a random feature order). With
  // min_samples_leaf = 1 and continuous data ties are absent here, so the trees must be
  // identical, with uniform and with balanced class weights (class 1 is about 20% of the
  // data). With min_samples_leaf = 20 many nodes have tied candidates (any feature that
  // puts the same few minority samples in a 20-sample child), so that case only requires the
  // node count, and the accuracy and the importances to within 5e-3.
  const std::vector<double> a = {3, -2, 1, 0.5, 0};
  const Dataset train = MakeLinear(2000, a, 3, 1.5), test = MakeLinear(1000, a, 4, 1.5);
  struct Case {
    int max_depth, min_leaf;
    bool balanced;
    double importance_tol, accuracy_tol;
  };
  const std::vector<Case> cases = {{5, 1, false, 1e-12, 0.0}, {5, 1, true, 1e-12, 0.0}, {7, 20, false, 5e-3, 5e-3}};
  std::string args = "--trees 1 --no-bootstrap --max-features all";
  for (const Case& c : cases) {
    args += fmt::format(" --config max_depth={},min_samples_leaf={},class_weight={}", c.max_depth, c.min_leaf,
                        c.balanced ? "balanced" : "none");
  }
  std::string skip;
  const auto fits = RunSklearn(train, test, args, &skip);
  if (!fits) {
    if (!skip.empty()) GTEST_SKIP() << skip;
    return;
  }
  ASSERT_EQ(fits->size(), cases.size());
  for (size_t ci = 0; ci < cases.size(); ++ci) {
    const Case& c = cases[ci];
    const nlohmann::json& ref = (*fits)[ci];
    ForestOptions o;
    o.n_trees = 1;
    o.bootstrap = false;
    o.max_features = 0;
    o.max_depth = c.max_depth;
    o.min_samples_leaf = c.min_leaf;
    o.class_weight = c.balanced ? ClassWeight::kBalanced : ClassWeight::kUniform;
    const RandomForest rf = RandomForest::Fit(train.X, train.y, o, 0);
    const std::vector<double> sk = ref["importances"].get<std::vector<double>>();
    const Vec theirs = Eigen::Map<const Vec>(sk.data(), sk.size());
    std::cout << "max_depth " << c.max_depth << " min_samples_leaf " << c.min_leaf << " balanced " << c.balanced
              << ": importances ours " << rf.FeatureImportances().transpose() << " sklearn " << theirs.transpose()
              << "; accuracy ours " << Accuracy(rf, test) << " sklearn " << ref["test_accuracy"].get<double>() << "\n";
    EXPECT_EQ(rf.NumNodes(), ref["n_nodes"].get<int64_t>()) << "max_depth " << c.max_depth;
    for (int j = 0; j < rf.NumFeatures(); ++j) {
      EXPECT_NEAR(rf.FeatureImportances()[j], sk[j], c.importance_tol)
          << "feature " << j << ", max_depth " << c.max_depth;
    }
    EXPECT_NEAR(Accuracy(rf, test), ref["test_accuracy"].get<double>(), c.accuracy_tol);
  }
}

}  // namespace
}  // namespace advshield::forest
