// Agreement with scikit-learn's RandomForestClassifier (scripts/sklearn_importances.py).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <numeric>
#include <optional>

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
Dataset MakeLinear(int64_t n, const std::vector<double>& a, uint64_t seed) {
  Rng rng(seed);
  const int d = static_cast<int>(a.size());
  Dataset ds{RowMat(n, d), std::vector<int>(n)};
  for (int64_t i = 0; i < n; ++i) {
    double s = 0.3 * rng.Normal();
    for (int j = 0; j < d; ++j) {
      ds.X(i, j) = static_cast<float>(rng.Uniform(-1.0, 1.0));
      s += a[j] * ds.X(i, j);
    }
    ds.y[i] = s > 0.0 ? 1 : 0;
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
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("advshield_forest_sklearn_" + std::to_string(getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Runs the reference script; nullopt (with *skip set) if python3 or sklearn is missing.
  std::optional<nlohmann::json> RunSklearn(const Dataset& train, const Dataset& test, const std::string& args,
                                           std::string* skip) {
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
    return nlohmann::json::parse(out);
  }

  fs::path dir_;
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
  const std::vector<double> sk = (*ref)["importances"].get<std::vector<double>>();
  const double sk_acc = (*ref)["test_accuracy"].get<double>();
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
  // identical. With min_samples_leaf = 20 many nodes have tied candidates (any feature that
  // puts the same few minority samples in a 20-sample child), so only the node count, the
  // accuracy and the importances to within a few 1e-3 agree.
  const std::vector<double> a = {3, -2, 1, 0.5, 0};
  const Dataset train = MakeLinear(2000, a, 3), test = MakeLinear(1000, a, 4);
  struct Case {
    int max_depth, min_leaf;
    double importance_tol, accuracy_tol;
  };
  for (const Case c : {Case{5, 1, 1e-12, 0.0}, Case{7, 20, 5e-3, 5e-3}}) {
    std::string skip;
    const auto ref = RunSklearn(train, test,
                                fmt::format("--trees 1 --no-bootstrap --max-features all --max-depth {} "
                                            "--min-samples-leaf {}",
                                            c.max_depth, c.min_leaf),
                                &skip);
    if (!ref) {
      if (!skip.empty()) GTEST_SKIP() << skip;
      return;
    }
    ForestOptions o;
    o.n_trees = 1;
    o.bootstrap = false;
    o.max_features = 0;
    o.max_depth = c.max_depth;
    o.min_samples_leaf = c.min_leaf;
    const RandomForest rf = RandomForest::Fit(train.X, train.y, o, 0);
    const std::vector<double> sk = (*ref)["importances"].get<std::vector<double>>();
    const Vec theirs = Eigen::Map<const Vec>(sk.data(), sk.size());
    std::cout << "max_depth " << c.max_depth << " min_samples_leaf " << c.min_leaf << ": importances ours "
              << rf.FeatureImportances().transpose() << " sklearn " << theirs.transpose() << "; accuracy ours "
              << Accuracy(rf, test) << " sklearn " << (*ref)["test_accuracy"].get<double>() << "\n";
    EXPECT_EQ(rf.NumNodes(), (*ref)["n_nodes"].get<int64_t>()) << "max_depth " << c.max_depth;
    for (int j = 0; j < rf.NumFeatures(); ++j) {
      EXPECT_NEAR(rf.FeatureImportances()[j], sk[j], c.importance_tol) << "feature " << j << ", max_depth " << c.max_depth;
    }
    EXPECT_NEAR(Accuracy(rf, test), (*ref)["test_accuracy"].get<double>(), c.accuracy_tol);
  }
}

}  // namespace
}  // namespace advshield::forest
