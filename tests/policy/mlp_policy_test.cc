#include "advshield/policy/mlp_policy.h"

#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <thread>

#include "../cli/cli_test_util.h"
#include "../temp_dir.h"
#include "advshield/core/error.h"
#include "advshield/envs/registry.h"

namespace advshield {
namespace {

namespace fs = std::filesystem;

/// A random 2 -> 5 (tanh) -> 4 (relu) -> 1 network for the pendulum, normalised, tanh output.
MlpPolicyData RandomPendulumPolicy(uint64_t seed, OutputSquash squash = OutputSquash::kTanh) {
  Rng rng(seed);
  MlpPolicyData d;
  const int widths[] = {2, 5, 4, 1};
  for (int k = 0; k < 3; ++k) {
    MatF W(widths[k + 1], widths[k]);
    VecF b(widths[k + 1]);
    for (int i = 0; i < W.size(); ++i) W.data()[i] = static_cast<float>(rng.Normal());
    for (int i = 0; i < b.size(); ++i) b[i] = static_cast<float>(0.3 * rng.Normal());
    d.weights.push_back(W);
    d.biases.push_back(b);
  }
  d.activations = {Activation::kTanh, Activation::kRelu, Activation::kIdentity};
  d.normalize_obs = true;
  d.obs_mean = Vec{{0.05, -0.1}};
  d.obs_var = Vec{{0.04, 0.25}};
  d.obs_clip = 5.0;
  d.squash = squash;
  d.action_low = Vec::Constant(1, -15.0);
  d.action_high = Vec::Constant(1, 15.0);
  d.env = "pendulum";
  d.algorithm = "manual";
  d.seed = seed;
  d.training_steps = 1234;
  return d;
}

TEST(MlpPolicy, HandComputedForwardPass) {
  // One hidden relu layer of 2 units, identity output, tanh squash to [-2, 4]:
  // h = relu([1 2; -1 0.5] z + [0.5, -1]), y = [3 -1] h + 0.25, a = 1 + 3 tanh(y).
  MlpPolicyData d;
  d.weights = {MatF{{1.0f, 2.0f}, {-1.0f, 0.5f}}, MatF{{3.0f, -1.0f}}};
  d.biases = {VecF{{0.5f, -1.0f}}, VecF{{0.25f}}};
  d.activations = {Activation::kRelu, Activation::kIdentity};
  d.normalize_obs = true;
  d.obs_mean = Vec{{1.0, 0.0}};
  d.obs_var = Vec{{4.0, 1.0}};
  d.obs_epsilon = 0.0;
  d.squash = OutputSquash::kTanh;
  d.action_low = Vec::Constant(1, -2.0);
  d.action_high = Vec::Constant(1, 4.0);
  MlpPolicy p(d);
  ActContext ctx;
  double a = 0.0;
  const double obs[2] = {2.0, -0.4};  // z = (0.5, -0.4)
  p.Act(obs, std::span<double>(&a, 1), ctx);
  const double h0 = std::max(0.0, 0.5 - 0.8 + 0.5), h1 = std::max(0.0, -0.5 - 0.2 - 1.0);
  const double y = 3.0 * h0 - h1 + 0.25;
  EXPECT_NEAR(a, 1.0 + 3.0 * std::tanh(y), 1e-6);

  // "clip" squash saturates at the bounds; "none" returns y itself.
  d.squash = OutputSquash::kClip;
  MlpPolicy pc(d);
  const double big[2] = {30.0, 0.0};  // z = (14.5, 0): h0 = 15, y = 45.25 -> clip 1 -> a = 4
  pc.Act(big, std::span<double>(&a, 1), ctx);
  EXPECT_DOUBLE_EQ(a, 4.0);
  d.squash = OutputSquash::kNone;
  d.normalize_obs = false;
  MlpPolicy pn(d);
  pn.Act(obs, std::span<double>(&a, 1), ctx);  // z = (2, -0.4): h0 = 2.5 - 0.8 = 1.7, h1 = 0
  EXPECT_NEAR(a, 3.0 * 1.7 + 0.25, 1e-5);
}

TEST(MlpPolicy, ObservationClipping) {
  MlpPolicyData d;
  d.weights = {MatF::Identity(2, 2)};
  d.biases = {VecF::Zero(2)};
  d.activations = {Activation::kIdentity};
  d.normalize_obs = true;
  d.obs_mean = Vec::Zero(2);
  d.obs_var = Vec::Ones(2);
  d.obs_epsilon = 0.0;
  d.obs_clip = 3.0;
  d.squash = OutputSquash::kNone;
  MlpPolicy p(d);
  ActContext ctx;
  double a[2];
  const double o[2] = {-10.0, 2.0};
  p.Act(o, a, ctx);
  EXPECT_DOUBLE_EQ(a[0], -3.0);
  EXPECT_DOUBLE_EQ(a[1], 2.0);
}

TEST(MlpPolicy, BatchMatchesSingleAndThreadsAgree) {
  MlpPolicy p(RandomPendulumPolicy(7));
  Rng rng(3);
  Mat obs(2, 37);
  for (int i = 0; i < obs.size(); ++i) obs.data()[i] = rng.Uniform(-1.0, 1.0);
  ActContext ctx;
  Mat batch;
  const std::vector<ActContext*> contexts(37, &ctx);
  p.ActBatch(obs, batch, contexts);
  ASSERT_EQ(batch.rows(), 1);
  ASSERT_EQ(batch.cols(), 37);
  std::vector<double> single(37);
  for (int j = 0; j < 37; ++j) {
    p.Act(std::span<const double>(obs.col(j).data(), 2), std::span<double>(&single[static_cast<size_t>(j)], 1), ctx);
    EXPECT_NEAR(batch(0, j), single[static_cast<size_t>(j)], 1e-5 * 15.0);
  }
  std::vector<std::vector<double>> per_thread(4, std::vector<double>(37));
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      ActContext c;
      for (int rep = 0; rep < 50; ++rep) {
        for (int j = 0; j < 37; ++j) {
          p.Act(std::span<const double>(obs.col(j).data(), 2), std::span<double>(&per_thread[t][j], 1), c);
        }
      }
    });
  }
  for (auto& th : threads) th.join();
  for (int t = 0; t < 4; ++t) EXPECT_EQ(per_thread[t], single);
}

TEST(PolicyFile, RoundTripIsExact) {
  const testing::ScopedTempDir tmp("mlp_test_roundtrip");
  const fs::path& dir = tmp.path();
  const std::string path = (dir / "p.policy").string();
  const MlpPolicyData d = RandomPendulumPolicy(11, OutputSquash::kClip);
  SaveMlpPolicy(path, d);
  // Written through a temporary beside it, which is gone: the directory holds the file alone.
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator{}), 1);
  const MlpPolicyData r = ReadMlpPolicy(path);
  ASSERT_EQ(r.weights.size(), d.weights.size());
  for (size_t k = 0; k < d.weights.size(); ++k) {
    EXPECT_EQ(r.weights[k], d.weights[k]);
    EXPECT_EQ(r.biases[k], d.biases[k]);
    EXPECT_EQ(r.activations[k], d.activations[k]);
  }
  EXPECT_EQ(r.obs_mean, d.obs_mean);
  EXPECT_EQ(r.obs_var, d.obs_var);
  EXPECT_EQ(r.obs_clip, d.obs_clip);
  EXPECT_EQ(r.obs_epsilon, d.obs_epsilon);
  EXPECT_EQ(r.squash, OutputSquash::kClip);
  EXPECT_EQ(r.action_low, d.action_low);
  EXPECT_EQ(r.action_high, d.action_high);
  EXPECT_EQ(r.env, "pendulum");
  EXPECT_EQ(r.algorithm, "manual");
  EXPECT_EQ(r.seed, 11u);
  EXPECT_EQ(r.training_steps, 1234);
}

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(PolicyFile, LoadingChecksTheEnvAndTheFile) {
  const testing::ScopedTempDir tmp("mlp_test_errors");
  const fs::path& dir = tmp.path();
  const std::string path = (dir / "p.policy").string();
  SaveMlpPolicy(path, RandomPendulumPolicy(5));
  const auto pendulum = MakeEnv("pendulum");
  EXPECT_NO_THROW(LoadMlpPolicy(path, *pendulum));
  const auto platoon = MakeEnv("car-platoon-4");
  EXPECT_NE(ErrorOf([&] { LoadMlpPolicy(path, *platoon); }).find("trained on env 'pendulum'"), std::string::npos);

  // Same name, different dims: a file claiming env car-platoon-4 with the pendulum's network.
  MlpPolicyData wrong = RandomPendulumPolicy(5);
  wrong.env = "car-platoon-4";
  SaveMlpPolicy(path, wrong);
  const std::string e = ErrorOf([&] { LoadMlpPolicy(path, *platoon); });
  EXPECT_NE(e.find(path), std::string::npos) << e;
  EXPECT_NE(e.find("takes 2 observations but env 'car-platoon-4' has 7"), std::string::npos) << e;

  // Not HDF5 at all.
  const std::string junk = (dir / "junk.policy").string();
  std::ofstream(junk) << "hello";
  EXPECT_NE(ErrorOf([&] { ReadMlpPolicy(junk); }).find("is not an HDF5 file"), std::string::npos);

  // A future version and an inconsistent bias are rejected with the file named.
  SaveMlpPolicy(path, RandomPendulumPolicy(5));
  {
    const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    ASSERT_GE(f, 0);
    const hid_t a = H5Aopen(f, "format_version", H5P_DEFAULT);
    const int64_t v = 99;
    H5Awrite(a, H5T_NATIVE_INT64, &v);
    H5Aclose(a);
    H5Fclose(f);
  }
  EXPECT_NE(ErrorOf([&] { ReadMlpPolicy(path); }).find("format_version 99 is not supported"), std::string::npos);
  MlpPolicyData bad = RandomPendulumPolicy(5);
  bad.biases[1] = VecF::Zero(3);
  EXPECT_NE(ErrorOf([&] { SaveMlpPolicy(path, bad); }).find("layer 1 bias has 3 entries but its weight has 4 rows"),
            std::string::npos);
}

TEST(PolicyFile, ResolvePolicyAndCliRollout) {
  const testing::ScopedTempDir tmp("mlp_test_resolve");
  const fs::path& dir = tmp.path();
  const std::string path = (dir / "p.policy").string();
  SaveMlpPolicy(path, RandomPendulumPolicy(9));
  const auto env = MakeEnv("pendulum");
  const auto p = ResolvePolicy(path, *env);
  EXPECT_NE(p->Describe().find("mlp 2-5tanh-4relu-1"), std::string::npos) << p->Describe();
  const auto r = testing::RunCli("rollout --env pendulum --policy " + path + " --episodes 3 --quiet");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("mlp 2-5tanh-4relu-1"), std::string::npos) << r.out;
  const auto bad = testing::RunCli("rollout --env car-platoon-4 --policy " + path + " --quiet");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("trained on env 'pendulum'"), std::string::npos) << bad.err;
  const auto missing = testing::RunCli("rollout --env pendulum --policy " + (dir / "nope.policy").string());
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_NE(missing.err.find("does not exist"), std::string::npos) << missing.err;
}

/// The ```python block of docs/policy-format.md.
std::string DocReader() {
  std::ifstream in(std::string(ADVSHIELD_SOURCE_DIR) + "/docs/policy-format.md");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  const size_t start = text.find("```python\n");
  if (start == std::string::npos) return "";
  const size_t end = text.find("```", start + 10);
  return text.substr(start + 10, end - start - 10);
}

TEST(PolicyFile, PythonReaderInDocsMatches) {
  if (std::system("/usr/bin/python3 -c 'import h5py, numpy' >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "/usr/bin/python3 with h5py and numpy is not available (apt install python3-h5py)";
  }
  const std::string reader = DocReader();
  ASSERT_FALSE(reader.empty()) << "no python block in docs/policy-format.md";
  const testing::ScopedTempDir tmp("mlp_test_python");
  const fs::path& dir = tmp.path();
  for (OutputSquash squash : {OutputSquash::kTanh, OutputSquash::kClip}) {
    const std::string path = (dir / "p.policy").string();
    const MlpPolicyData d = RandomPendulumPolicy(21, squash);
    SaveMlpPolicy(path, d);
    MlpPolicy policy(d);
    Rng rng(4);
    Mat obs(2, 16);
    for (int i = 0; i < obs.size(); ++i) obs.data()[i] = rng.Uniform(-1.5, 1.5);
    const std::string script = (dir / "reader.py").string();
    {
      std::ofstream py(script);
      py << reader << "\nimport sys\np = load_policy(sys.argv[1])\nobs = np.array([\n";
      for (int j = 0; j < obs.cols(); ++j) py << fmt::format("[{:.17g}, {:.17g}],\n", obs(0, j), obs(1, j));
      py << "])\nassert p['env'] == 'pendulum' and p['training_steps'] == 1234 and p['seed'] == 21\n";
      py << "for a in act(p, obs):\n    print(repr(float(a[0])))\n";
    }
    const std::string out_file = (dir / "out.txt").string();
    ASSERT_EQ(std::system(("/usr/bin/python3 " + script + " " + path + " > " + out_file).c_str()), 0);
    std::ifstream out(out_file);
    ActContext ctx;
    for (int j = 0; j < obs.cols(); ++j) {
      double py_a = 0.0, cpp_a = 0.0;
      ASSERT_TRUE(out >> py_a) << "python printed too few actions";
      policy.Act(std::span<const double>(obs.col(j).data(), 2), std::span<double>(&cpp_a, 1), ctx);
      EXPECT_NEAR(cpp_a, py_a, 1e-5 * 15.0) << "observation " << j;
    }
  }
}

}  // namespace
}  // namespace advshield
