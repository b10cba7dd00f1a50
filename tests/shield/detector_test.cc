#include "advshield/shield/detector.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

#include "advshield/attack/attack.h"
#include "advshield/core/error.h"
#include "advshield/core/rng.h"
#include "advshield/envs/registry.h"
#include "advshield/io/hdf5.h"

namespace advshield {
namespace {

std::string Path(const std::string& name) {
  const std::string dir = ::testing::TempDir() + "/detector_test";
  std::filesystem::create_directories(dir);
  return dir + "/" + name;
}

// A random attack on the weak pendulum victim of scripts/demo.sh, made once.
struct Pendulum {
  std::unique_ptr<Env> env;
  std::unique_ptr<Policy> policy;
  Spec spec;
  NominalTrajectory nominal;
  AttackSet set;
};

const Pendulum& P() {
  static const Pendulum* p = [] {
    auto* q = new Pendulum;
    q->env = MakeEnv("pendulum");
    q->policy = ResolvePolicy("0.35*lqr", *q->env);
    q->spec = Spec::Parse(q->env->Spec().default_spec, q->env->Spec().variables);
    q->nominal = MakeNominal(*q->env, *q->policy, q->spec, 1);
    const PerturbationBox box = MakeBox(q->env->Spec(), q->env->Spec().default_filter, 0.15);
    AttackOptions o;
    o.seed = 1;
    o.threads = 2;
    q->set = RandomAttack(*q->env, *q->policy, q->spec, q->nominal, box, 300, o);
    return q;
  }();
  return *p;
}

std::vector<double> Row(const RowMat& m, int64_t r) {
  return std::vector<double>(m.row(r).data(), m.row(r).data() + m.cols());
}

TEST(DetectorData, LabelsEveryStateOfSafeAndUnsafeRollouts) {
  const Pendulum& p = P();
  const AttackSet& set = p.set;
  const int64_t unsafe_evals = set.UnsafeCount();
  ASSERT_GT(unsafe_evals, 5) << "the attack should find unsafe states";
  ASSERT_GT(static_cast<int64_t>(set.evals.size()) - unsafe_evals, 5);
  const int T = p.nominal.Horizon();
  int64_t safe_rows = T + 1, unsafe_rows = 0;
  for (const auto& e : set.evals) (e.unsafe ? unsafe_rows : safe_rows) += e.steps + 1;

  DetectorDataOptions o;
  o.max_safe = o.max_unsafe = 1000000;
  o.threads = 2;
  const DetectorDataset d = BuildDetectorDataset(*p.env, *p.policy, p.spec, p.nominal, set, o);
  EXPECT_EQ(d.env, "pendulum");
  EXPECT_EQ(d.obs_names, p.env->Spec().obs_names);
  EXPECT_EQ(d.UnsafeCount(), unsafe_rows);
  EXPECT_EQ(d.Size() - d.UnsafeCount(), safe_rows);
  ASSERT_EQ(d.obs.rows(), d.Size());
  // Layout: nominal rows, then each safe rollout (first row = its perturbed state), then the
  // unsafe rollouts as recorded.
  for (int t = 0; t <= T; ++t) {
    ASSERT_EQ(Row(d.obs, t), Row(p.nominal.trajectory.obs, t));
    EXPECT_EQ(d.labels[t], kSafeLabel);
  }
  int64_t row = T + 1;
  for (size_t i = 0; i < set.evals.size(); ++i) {
    if (set.evals[i].unsafe) continue;
    ASSERT_EQ(Row(d.obs, row), Row(set.perturbed_obs, static_cast<int64_t>(i))) << "eval " << i;
    row += set.evals[i].steps + 1;
  }
  EXPECT_EQ(row, safe_rows);
  for (size_t r = 0; r < set.unsafe_eval.size(); ++r) {
    const int64_t first = safe_rows + set.unsafe_offsets[r];
    EXPECT_EQ(Row(d.obs, first), Row(set.perturbed_obs, set.unsafe_eval[r]));
    EXPECT_EQ(d.labels[first], kUnsafeLabel);
  }
  // Every safe row satisfies the spec's safe set |x| < 0.5 (obs = state for the pendulum).
  for (int64_t i = 0; i < d.Size(); ++i) {
    if (d.labels[i] == kSafeLabel) {
      ASSERT_LT(d.obs.row(i).cwiseAbs().maxCoeff(), 0.5) << i;
    }
  }
  // The last row of each unsafe rollout violates it.
  for (size_t r = 0; r < set.unsafe_eval.size(); ++r) {
    EXPECT_GE(d.obs.row(safe_rows + set.unsafe_offsets[r + 1] - 1).cwiseAbs().maxCoeff(), 0.5);
  }
}

TEST(DetectorData, CappedSubsampleIsASubsetAndThreadIndependent) {
  const Pendulum& p = P();
  DetectorDataOptions all;
  all.max_safe = all.max_unsafe = 1000000;
  const DetectorDataset full = BuildDetectorDataset(*p.env, *p.policy, p.spec, p.nominal, p.set, all);
  DetectorDataOptions o;
  o.max_safe = 700;
  o.max_unsafe = 150;
  o.seed = 5;
  o.threads = 1;
  const DetectorDataset a = BuildDetectorDataset(*p.env, *p.policy, p.spec, p.nominal, p.set, o);
  o.threads = 3;
  const DetectorDataset b = BuildDetectorDataset(*p.env, *p.policy, p.spec, p.nominal, p.set, o);
  EXPECT_EQ(a.Size(), 850);
  EXPECT_EQ(a.UnsafeCount(), 150);
  EXPECT_EQ(a.obs, b.obs);
  EXPECT_EQ(a.labels, b.labels);
  std::set<std::pair<std::vector<double>, int>> rows;
  for (int64_t i = 0; i < full.Size(); ++i) rows.insert({Row(full.obs, i), full.labels[i]});
  for (int64_t i = 0; i < a.Size(); ++i) EXPECT_TRUE(rows.count({Row(a.obs, i), a.labels[i]})) << i;
  o.seed = 6;
  const DetectorDataset c = BuildDetectorDataset(*p.env, *p.policy, p.spec, p.nominal, p.set, o);
  EXPECT_NE(a.obs, c.obs);
}

TEST(DetectorData, ReplayNominalRebuildsSnapshotsOfAStoredSet) {
  const Pendulum& p = P();
  const std::string file = Path("attack.h5");
  SaveAttackSet(p.set, file);
  const AttackSet loaded = LoadAttackSet(file);
  ASSERT_TRUE(loaded.nominal.snapshots.empty());
  const NominalTrajectory nom = ReplayNominal(*p.env, *p.policy, p.spec, loaded);
  EXPECT_EQ(nom.Horizon(), p.nominal.Horizon());
  EXPECT_EQ(nom.trajectory.states, p.nominal.trajectory.states);
  DetectorDataOptions o;
  o.max_safe = 500;
  o.max_unsafe = 100;
  const DetectorDataset a = BuildDetectorDataset(*p.env, *p.policy, p.spec, p.nominal, p.set, o);
  const DetectorDataset b = BuildDetectorDataset(*p.env, *p.policy, p.spec, nom, loaded, o);
  EXPECT_EQ(a.obs, b.obs);
  EXPECT_EQ(a.labels, b.labels);
  // Another victim neither replays the nominal trajectory nor the evaluations.
  const auto other = ResolvePolicy("0.3*lqr", *p.env);
  try {
    ReplayNominal(*p.env, *other, p.spec, loaded);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("made with another policy"), std::string::npos) << e.what();
  }
  try {
    BuildDetectorDataset(*p.env, *other, p.spec, nom, loaded, o);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("made with another policy"), std::string::npos) << e.what();
  }
  const auto platoon = MakeEnv("car-platoon-4");
  EXPECT_THROW(ReplayNominal(*platoon, *p.policy, p.spec, loaded), InputError);
  o.max_safe = 0;
  EXPECT_THROW(BuildDetectorDataset(*p.env, *p.policy, p.spec, nom, loaded, o), InputError);
}

DetectorDataset Synthetic(int64_t n_safe, int64_t n_unsafe, uint64_t seed) {
  DetectorDataset d;
  d.env = "pendulum";
  d.obs_names = {"x0", "x1"};
  d.obs.resize(n_safe + n_unsafe, 2);
  Rng rng(seed);
  for (int64_t i = 0; i < d.obs.rows(); ++i) {
    const bool unsafe = i >= n_safe;
    // Linearly separable with a gap: unsafe iff x0 + x1 > 0.3.
    double a, b;
    do {
      a = rng.Uniform(-1.0, 1.0);
      b = rng.Uniform(-1.0, 1.0);
    } while (unsafe ? a + b < 0.35 : a + b > 0.25);
    d.obs(i, 0) = a;
    d.obs(i, 1) = b;
    d.labels.push_back(unsafe ? kUnsafeLabel : kSafeLabel);
  }
  return d;
}

TEST(DetectorData, StratifiedSplitKeepsClassRatios) {
  const DetectorDataset d = Synthetic(1000, 101, 3);
  const auto [a, b] = SplitDataset(d, 0.2, 7);
  EXPECT_EQ(b.Size(), 200 + 20);
  EXPECT_EQ(b.UnsafeCount(), 20);
  EXPECT_EQ(a.Size(), 800 + 81);
  EXPECT_EQ(a.UnsafeCount(), 81);
  // A partition of the rows.
  std::set<std::vector<double>> all;
  for (int64_t i = 0; i < a.Size(); ++i) all.insert(Row(a.obs, i));
  for (int64_t i = 0; i < b.Size(); ++i) all.insert(Row(b.obs, i));
  EXPECT_EQ(static_cast<int64_t>(all.size()), d.Size());
  const auto [a2, b2] = SplitDataset(d, 0.2, 7);
  EXPECT_EQ(b2.obs, b.obs);
  const auto [a3, b3] = SplitDataset(d, 0.2, 8);
  EXPECT_NE(b3.obs, b.obs);
  EXPECT_THROW(SplitDataset(d, 1.0, 0), InputError);
  EXPECT_THROW(SplitDataset(d, -0.1, 0), InputError);
}

TEST(DetectorData, SaveLoadAndMerge) {
  const DetectorDataset d = Synthetic(50, 20, 1);
  SaveDetectorDataset(d, Path("data.h5"));
  const DetectorDataset e = LoadDetectorDataset(Path("data.h5"));
  EXPECT_EQ(e.env, d.env);
  EXPECT_EQ(e.obs_names, d.obs_names);
  EXPECT_EQ(e.obs, d.obs);
  EXPECT_EQ(e.labels, d.labels);
  const DetectorDataset m = MergeDatasets({d, Synthetic(10, 5, 2)});
  EXPECT_EQ(m.Size(), 85);
  EXPECT_EQ(m.UnsafeCount(), 25);
  DetectorDataset other = Synthetic(5, 5, 3);
  other.env = "car-platoon-4";
  EXPECT_THROW(MergeDatasets({d, other}), InputError);
  other.env = "pendulum";
  other.obs_names = {"a", "b"};
  EXPECT_THROW(MergeDatasets({d, other}), InputError);
  SaveAttackSet(P().set, Path("not_data.h5"));
  try {
    LoadDetectorDataset(Path("not_data.h5"));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is not an advshield detector dataset"), std::string::npos) << e.what();
  }
}

// A detector whose margin is the first observation entry (for metric known answers).
class FirstEntryDetector final : public Detector {
 public:
  std::string Kind() const override { return "test"; }
  int ObsDim() const override { return 1; }
  double Margin(std::span<const double> obs) const override { return obs[0]; }
  std::string Describe() const override { return "test"; }
};

DetectorDataset FromMargins(const std::vector<double>& margins, const std::vector<int>& labels) {
  DetectorDataset d;
  d.env = "test";
  d.obs_names = {"m"};
  d.obs = Eigen::Map<const Vec>(margins.data(), static_cast<Eigen::Index>(margins.size()));
  d.labels = labels;
  return d;
}

TEST(DetectorMetrics, ConfusionCountsRatesAndAucWithTies) {
  // Unsafe margins -0.5, 0, 0.2; safe margins 0, 0.3, 0.8, -0.6. Scores -m: of the 12
  // (unsafe, safe) pairs, the unsafe score is higher in 7 and tied in 1: AUC = 7.5 / 12.
  const DetectorDataset d = FromMargins({-0.5, 0.0, 0.2, 0.0, 0.3, 0.8, -0.6}, {1, 1, 1, 0, 0, 0, 0});
  const FirstEntryDetector det;
  const DetectorMetrics m = EvaluateDetector(det, d, 0.0);
  EXPECT_EQ(m.n, 7);
  EXPECT_EQ(m.tp, 2);  // -0.5, 0 fire (m <= C)
  EXPECT_EQ(m.fn, 1);
  EXPECT_EQ(m.fp, 2);  // 0, -0.6
  EXPECT_EQ(m.tn, 2);
  EXPECT_DOUBLE_EQ(m.accuracy, 4.0 / 7.0);
  EXPECT_DOUBLE_EQ(m.auc, 0.625);
  const Rate tpr = ClopperPearson(2, 3);
  EXPECT_EQ(m.tpr.count, 2);
  EXPECT_EQ(m.tpr.total, 3);
  EXPECT_DOUBLE_EQ(m.tpr.lo, tpr.lo);
  EXPECT_DOUBLE_EQ(m.tpr.hi, tpr.hi);
  EXPECT_DOUBLE_EQ(m.fpr.value, 0.5);
  const DetectorMetrics c = EvaluateDetector(det, d, 0.25, 2);
  EXPECT_EQ(c.tp, 3);
  EXPECT_EQ(c.fp, 2);
  EXPECT_DOUBLE_EQ(c.auc, 0.625);  // threshold-free
  const auto j = nlohmann::json::parse(DetectorMetricsJson(c));
  EXPECT_EQ(j["tp"], 3);
  EXPECT_EQ(j["tpr"]["count"], 3);
  EXPECT_EQ(j["tpr"]["ci95"].size(), 2u);
  EXPECT_DOUBLE_EQ(j["auc"].get<double>(), 0.625);
  EXPECT_DOUBLE_EQ(j["threshold"].get<double>(), 0.25);
  // Perfect separation and the reverse.
  EXPECT_DOUBLE_EQ(EvaluateDetector(det, FromMargins({-1, -0.9, 0.5, 1}, {1, 1, 0, 0}), 0).auc, 1.0);
  EXPECT_DOUBLE_EQ(EvaluateDetector(det, FromMargins({-1, -0.9, 0.5, 1}, {0, 0, 1, 1}), 0).auc, 0.0);
  EXPECT_TRUE(std::isnan(EvaluateDetector(det, FromMargins({-1, 1}, {0, 0}), 0).auc));
  EXPECT_THROW(EvaluateDetector(det, d, std::nan("")), InputError);
}

// obs 2 -> 8 -> 2 with ReLU, random weights, normalised inputs.
MlpPolicyData RandomNet(uint64_t seed) {
  Rng rng(seed);
  MlpPolicyData net;
  net.weights = {MatF(8, 2), MatF(2, 8)};
  net.biases = {VecF(8), VecF(2)};
  for (auto& w : net.weights) {
    for (int i = 0; i < w.size(); ++i) w.data()[i] = static_cast<float>(rng.Normal());
  }
  for (auto& b : net.biases) {
    for (int i = 0; i < b.size(); ++i) b[i] = static_cast<float>(rng.Normal() * 0.1);
  }
  net.activations = {Activation::kRelu, Activation::kIdentity};
  net.normalize_obs = true;
  net.obs_mean = Vec{{0.1, -0.2}};
  net.obs_var = Vec{{0.04, 0.25}};
  net.squash = OutputSquash::kNone;
  net.env = "pendulum";
  return net;
}

TEST(MlpDetector, MarginIsTheSoftmaxDifference) {
  MlpPolicyData id;
  id.weights = {MatF::Identity(2, 2)};
  id.biases = {VecF::Zero(2)};
  id.activations = {Activation::kIdentity};
  id.squash = OutputSquash::kNone;
  auto det = MakeMlpDetector(id);
  EXPECT_EQ(det->Kind(), "mlp");
  for (const auto& [a, b] : std::vector<std::pair<double, double>>{{0.3, -1.2}, {2.0, 2.0}, {-4.0, 1.0}}) {
    const double o[2] = {a, b};
    const double p0 = std::exp(a) / (std::exp(a) + std::exp(b));
    EXPECT_NEAR(det->Margin(o), p0 - (1.0 - p0), 1e-6) << a << " " << b;
  }
  const double big[2] = {1000.0, -1000.0};
  EXPECT_EQ(det->Margin(big), 1.0);
  EXPECT_TRUE(det->Fires(std::vector<double>{-1.0, 1.0}, 0.0));
  EXPECT_FALSE(det->Fires(std::vector<double>{1.0, -1.0}, 0.0));
  // Wrong shapes are rejected.
  MlpPolicyData three = id;
  three.weights = {MatF::Identity(3, 2)};
  three.biases = {VecF::Zero(3)};
  EXPECT_THROW(MakeMlpDetector(three), InputError);
  MlpPolicyData squashed = id;
  squashed.squash = OutputSquash::kTanh;
  squashed.action_low = Vec::Constant(2, -1);
  squashed.action_high = Vec::Constant(2, 1);
  EXPECT_THROW(MakeMlpDetector(squashed), InputError);
}

TEST(ForestDetector, SeparatesALinearlySeparableDataset) {
  const DetectorDataset train = Synthetic(400, 300, 11), test = Synthetic(300, 200, 12);
  forest::ForestOptions o;
  o.n_trees = 30;
  o.threads = 2;
  auto det = FitForestDetector(train, o, 4);
  EXPECT_EQ(det->Kind(), "forest");
  EXPECT_EQ(det->env, "pendulum");
  const DetectorMetrics m = EvaluateDetector(*det, test, 0.0, 2);
  EXPECT_GT(m.accuracy, 0.95);
  EXPECT_GT(m.auc, 0.98);
  const Vec margins = det->Margins(test.obs, 2);
  EXPECT_LE(margins.maxCoeff(), 1.0);
  EXPECT_GE(margins.minCoeff(), -1.0);
  const double far_safe[2] = {-0.9, -0.9}, far_unsafe[2] = {0.9, 0.9};
  EXPECT_FALSE(det->Fires(far_safe, 0.0));
  EXPECT_TRUE(det->Fires(far_unsafe, 0.0));
  EXPECT_THROW(FitForestDetector(Synthetic(20, 0, 1), o, 0), InputError);
}

TEST(DetectorFile, RoundTripOfBothKindsGivesBitExactMargins) {
  const DetectorDataset test = Synthetic(200, 100, 21);
  auto mlp = MakeMlpDetector(RandomNet(3));
  mlp->obs_names = {"x0", "x1"};
  mlp->training = {{"note", "hand-made"}};
  forest::ForestOptions o;
  o.n_trees = 10;
  auto rf = FitForestDetector(Synthetic(200, 100, 22), o, 1);
  rf->training = {{"trees", 10}};
  for (Detector* det : {mlp.get(), rf.get()}) {
    const std::string file = Path(det->Kind() + ".det");
    SaveDetector(*det, file);
    const EnvSpec& es = P().env->Spec();
    const auto back = LoadDetector(file, &es);
    EXPECT_EQ(back->Kind(), det->Kind());
    EXPECT_EQ(back->env, "pendulum");
    EXPECT_EQ(back->obs_names, det->obs_names);
    EXPECT_EQ(back->training, det->training);
    const Vec a = det->Margins(test.obs), b = back->Margins(test.obs, 2);
    EXPECT_EQ(a, b) << det->Kind();
    EXPECT_GT((a.array() > 0).count(), 0);
    EXPECT_GT((a.array() < 0).count(), 0);
  }
}

TEST(DetectorFile, LoadRejectsOtherEnvsDimsAndFiles) {
  auto det = MakeMlpDetector(RandomNet(1));
  det->obs_names = {"x0", "x1"};
  const std::string file = Path("reject.det");
  SaveDetector(*det, file);
  auto message = [&](const std::string& path, const EnvSpec* expect) -> std::string {
    try {
      LoadDetector(path, expect);
    } catch (const InputError& e) {
      return e.what();
    }
    return "no error";
  };
  const auto platoon = MakeEnv("car-platoon-4");
  std::string m = message(file, &platoon->Spec());
  EXPECT_NE(m.find(file), std::string::npos) << m;
  EXPECT_NE(m.find("'pendulum'"), std::string::npos) << m;
  EXPECT_NE(m.find("'car-platoon-4'"), std::string::npos) << m;
  EnvSpec wide = P().env->Spec();
  wide.obs_names.push_back("extra");
  m = message(file, &wide);
  EXPECT_NE(m.find(file), std::string::npos) << m;
  EXPECT_NE(m.find("takes 2"), std::string::npos) << m;
  EXPECT_NE(m.find("has 3"), std::string::npos) << m;
  // Files of other kinds.
  SaveDetectorDataset(Synthetic(5, 5, 1), Path("a_dataset.h5"));
  m = message(Path("a_dataset.h5"), nullptr);
  EXPECT_NE(m.find("is not an advshield detector file"), std::string::npos) << m;
  std::ofstream(Path("text.det")) << "not hdf5\n";
  m = message(Path("text.det"), nullptr);
  EXPECT_NE(m.find("not an HDF5 file"), std::string::npos) << m;
  m = message(Path("missing.det"), nullptr);
  EXPECT_NE(m.find("does not exist"), std::string::npos) << m;
  // A detector file whose network is missing.
  {
    const h5::Node f = h5::CreateFile(Path("broken.det"));
    f.SetAttr("format", std::string("advshield.detector"));
    f.SetAttr("version", int64_t{1});
    f.SetAttr("kind", std::string("mlp"));
    f.SetAttr("env", std::string("pendulum"));
    f.SetAttr("obs_names", std::string(R"(["x0","x1"])"));
    f.SetAttr("obs_dim", int64_t{2});
    f.SetAttr("training_json", std::string("{}"));
  }
  m = message(Path("broken.det"), nullptr);
  EXPECT_NE(m.find(Path("broken.det")), std::string::npos) << m;
  EXPECT_NE(m.find("mlp"), std::string::npos) << m;
}

}  // namespace
}  // namespace advshield
