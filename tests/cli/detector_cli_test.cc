#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "cli_test_util.h"

namespace advshield {
namespace {

using testing::RunCli;

// One attack set and its detector dataset, made once for every test here.
struct Files {
  std::string dir, attack, data, det;
};

const Files& Made() {
  static const Files f = [] {
    Files x;
    x.dir = ::testing::TempDir() + "/detector_cli";
    std::filesystem::remove_all(x.dir);
    x.attack = x.dir + "/attack_random.h5";
    x.data = x.dir + "/data.h5";
    x.det = x.dir + "/forest.det";
    const auto a = RunCli(
        "attack --env pendulum --policy '0.35*lqr' --method random --eps 0.15 --samples 300 --seed 1 "
        "--threads 2 --quiet --out " +
        x.dir);
    EXPECT_EQ(a.exit_code, 0) << a.err;
    const auto d = RunCli("detector data --env pendulum --policy '0.35*lqr' --attack " + x.attack +
                          " --max-safe 3000 --threads 2 --seed 2 --out " + x.data);
    EXPECT_EQ(d.exit_code, 0) << d.err;
    EXPECT_NE(d.out.find("wrote " + x.data), std::string::npos) << d.out;
    return x;
  }();
  return f;
}

TEST(DetectorCli, DataTrainEvalAndBadInput) {
  const Files& f = Made();
  const auto t = RunCli("detector train --data " + f.data + " --kind forest --trees 20 --seed 1 --out " + f.det);
  ASSERT_EQ(t.exit_code, 0) << t.err;
  for (const char* key : {"held-out", "accuracy", "TPR", "FPR", "AUC", "[95% CI"}) {
    EXPECT_NE(t.out.find(key), std::string::npos) << key << "\n" << t.out;
  }
  const auto e = RunCli("detector eval --detector " + f.det + " --data " + f.data + " --json");
  ASSERT_EQ(e.exit_code, 0) << e.err;
  const auto j = nlohmann::json::parse(e.out);
  EXPECT_EQ(j["tp"].get<int64_t>() + j["fp"].get<int64_t>() + j["tn"].get<int64_t>() + j["fn"].get<int64_t>(),
            j["n"].get<int64_t>());
  EXPECT_GT(j["auc"].get<double>(), 0.5);
  // --c 1 fires on every row (margins are <= 1).
  const auto all = RunCli("detector eval --detector " + f.det + " --data " + f.data + " --json --c 1");
  ASSERT_EQ(all.exit_code, 0) << all.err;
  const auto ja = nlohmann::json::parse(all.out);
  EXPECT_EQ(ja["tn"], 0);
  EXPECT_EQ(ja["fn"], 0);
  // The MLP kind either trains (libtorch build) or says why it cannot.
  const auto m = RunCli("detector train --data " + f.data +
                        " --kind mlp --hidden 16 --learning-rates 1e-2 --batch-sizes 256 "
                        "--min-epochs 2 --max-epochs 3 --out " +
                        f.dir + "/mlp.det");
  if (m.exit_code == 0) {
    EXPECT_NE(m.out.find("chosen: lr 0.01 batch 256"), std::string::npos) << m.out;
  } else {
    EXPECT_EQ(m.exit_code, 2);
    EXPECT_NE(m.err.find("--kind mlp needs libtorch"), std::string::npos) << m.err;
  }

  // Bad input: exit code 2 and one line naming the value (one test, so that the attack set
  // above is made once per process).
  const std::string data = " --data " + f.data;
  const std::pair<std::string, std::string> cases[] = {
      {"detector data --env pendulum --policy '0.3*lqr' --attack " + f.attack + " --out " + f.dir + "/x.h5",
       "made with another policy"},
      {"detector data --env car-platoon-4 --policy lqr --attack " + f.attack + " --out " + f.dir + "/x.h5",
       "was made on env 'pendulum' but --env is 'car-platoon-4'"},
      {"detector data --env pendulum --policy '0.35*lqr' --attack " + f.attack + " --max-safe 0 --out " + f.dir +
           "/x.h5",
       "--max-safe 0"},
      {"detector train" + data + " --kind tree --out " + f.dir + "/x.det", "--kind tree"},
      {"detector train" + data + " --kind forest --test-fraction 1.5 --out " + f.dir + "/x.det", "--test-fraction 1.5"},
      {"detector train --data " + f.attack + " --kind forest --out " + f.dir + "/x.det",
       "is not an advshield detector dataset"},
      {"detector eval --detector " + f.data + data, "is not an advshield detector file"},
  };
  for (const auto& [args, message] : cases) {
    const auto r = RunCli(args);
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.err;
    EXPECT_NE(r.err.find(message), std::string::npos) << args << "\nstderr: " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
  // MLP flags are checked in a libtorch build; otherwise the kind itself is refused.
  for (const std::string flags : {"--min-epochs 9 --max-epochs 3", "--learning-rates 0", "--hidden 16,0"}) {
    const auto r = RunCli("detector train" + data + " --kind mlp " + flags + " --out " + f.dir + "/x.det");
    EXPECT_EQ(r.exit_code, 2) << flags << "\n" << r.err;
    const bool named = r.err.find(flags.substr(0, flags.find(' '))) != std::string::npos ||
                       r.err.find("needs libtorch") != std::string::npos;
    EXPECT_TRUE(named) << flags << "\n" << r.err;
  }
}

}  // namespace
}  // namespace advshield
