// Known-answer tests of the learning building blocks that need no libtorch in this file,
// and end-to-end determinism/resume tests of the trainers (tiny networks, few steps).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "../cli/cli_test_util.h"
#include "../temp_dir.h"
#include "advshield/core/error.h"
#include "advshield/core/rng.h"
#include "advshield/envs/registry.h"
#include "advshield/io/files.h"
#include "advshield/learn/gae.h"
#include "advshield/learn/imitation.h"
#include "advshield/learn/replay_buffer.h"
#include "advshield/learn/train.h"

namespace advshield::learn {
namespace {

namespace fs = std::filesystem;

TEST(Gae, MatchesHandComputation) {
  // Steps 0,1 of one episode that terminates after step 1; step 2 starts a new episode that
  // is truncated after step 2 (bootstrap from V(s3) = 4, but no recursion past it); step 3
  // is the last of the rollout (bootstrap from next value 5).
  const double g = 0.9, l = 0.8;
  const std::vector<double> r = {1.0, 2.0, 3.0, -1.0};
  const std::vector<double> v = {0.5, 1.0, 2.0, 1.5};
  const std::vector<double> nv = {1.0, 7.0, 4.0, 5.0};
  const std::vector<bool> term = {false, true, false, false};
  const std::vector<bool> end = {false, true, true, false};
  const GaeResult res = ComputeGae(r, v, nv, term, end, g, l);
  const double d3 = -1.0 + g * 5.0 - 1.5;  // 1.0
  const double d2 = 3.0 + g * 4.0 - 2.0;   // 4.6
  const double d1 = 2.0 - 1.0;             // terminal: no bootstrap -> 1.0
  const double d0 = 1.0 + g * 1.0 - 0.5;   // 1.4
  const double a3 = d3, a2 = d2, a1 = d1, a0 = d0 + g * l * a1;
  EXPECT_NEAR(res.advantages[3], a3, 1e-12);
  EXPECT_NEAR(res.advantages[2], a2, 1e-12);
  EXPECT_NEAR(res.advantages[1], a1, 1e-12);
  EXPECT_NEAR(res.advantages[0], a0, 1e-12);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(res.returns[i], res.advantages[i] + v[i], 1e-12);
  // lambda = 1 and V = 0 gives discounted Monte-Carlo returns within the episode.
  const GaeResult mc = ComputeGae(r, std::vector<double>(4, 0.0), std::vector<double>(4, 0.0), term, end, g, 1.0);
  EXPECT_NEAR(mc.returns[0], 1.0 + g * 2.0, 1e-12);
  EXPECT_NEAR(mc.returns[3], -1.0, 1e-12);
}

TEST(RunningMeanStd, MatchesBatchStatistics) {
  Rng rng(5);
  Mat data(2, 1000);
  for (int j = 0; j < 1000; ++j) {
    data(0, j) = 3.0 + 2.0 * rng.Normal();
    data(1, j) = -1.0 + 0.5 * rng.Uniform();
  }
  RunningMeanStd rms(2);
  for (int start = 0; start < 1000; start += 100) rms.Update(Mat(data.middleCols(start, 100)));
  const Vec mean = data.rowwise().mean();
  const Vec var = (data.colwise() - mean).array().square().rowwise().mean();
  // count starts at 1e-4 with mean 0, var 1: the prior's weight is 1e-7 of the data's.
  EXPECT_NEAR(rms.mean[0], mean[0], 1e-5);
  EXPECT_NEAR(rms.mean[1], mean[1], 1e-5);
  EXPECT_NEAR(rms.var[0], var[0], 1e-4);
  EXPECT_NEAR(rms.var[1], var[1], 1e-5);
  EXPECT_NEAR(rms.count, 1000.0001, 1e-9);
  // Single-sample updates agree with the batch form.
  RunningMeanStd one(2);
  for (int j = 0; j < 1000; ++j) one.Update(std::span<const double>(data.col(j).data(), 2));
  EXPECT_NEAR(one.mean[0], rms.mean[0], 1e-9);
  EXPECT_NEAR(one.var[0], rms.var[0], 1e-8);
}

TEST(ReplayBuffer, RingOverwriteAndUniformSampling) {
  ReplayBuffer buf(1, 1, 4);
  for (int i = 0; i < 6; ++i) {
    const double o = i, a = -i, no = i + 1;
    buf.Add(std::span<const double>(&o, 1), std::span<const double>(&a, 1), 10.0 * i, std::span<const double>(&no, 1),
            i == 5);
  }
  ASSERT_EQ(buf.Size(), 4);
  EXPECT_EQ(buf.Position(), 2);
  // Slots 0,1 hold transitions 4,5; slots 2,3 still hold 2,3.
  EXPECT_EQ(buf.Obs(), (std::vector<float>{4, 5, 2, 3}));
  EXPECT_EQ(buf.NextObs(), (std::vector<float>{5, 6, 3, 4}));
  EXPECT_EQ(buf.Actions(), (std::vector<float>{-4, -5, -2, -3}));
  EXPECT_EQ(buf.Rewards(), (std::vector<float>{40, 50, 20, 30}));
  EXPECT_EQ(buf.Terminated(), (std::vector<float>{0, 1, 0, 0}));
  // 40000 draws: each slot's count is Binomial(40000, 1/4): mean 10000, std ~87.
  Rng rng(1);
  std::vector<int64_t> idx;
  buf.SampleIndices(40000, rng, idx);
  int counts[4] = {0, 0, 0, 0};
  for (auto i : idx) {
    ASSERT_GE(i, 0);
    ASSERT_LT(i, 4);
    ++counts[i];
  }
  for (int c : counts) EXPECT_NEAR(c, 10000, 450);
  Rng a(9), b(9);
  std::vector<int64_t> from_a, from_b;
  buf.SampleIndices(50, a, from_a);
  buf.SampleIndices(50, b, from_b);
  EXPECT_EQ(from_a, from_b);
}

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(HyperParams, StrictYaml) {
  const HyperParams hp =
      ParseHyperParams("ppo", "n_steps: 128\nbatch_size: 32\nhidden: [16, 8]\nactivation: relu\n", "t");
  EXPECT_EQ(hp.n_steps, 128);
  EXPECT_EQ(hp.batch_size, 32);
  EXPECT_EQ(hp.hidden, (std::vector<int>{16, 8}));
  EXPECT_EQ(hp.activation, "relu");
  EXPECT_EQ(hp.learning_rate, 3e-4);  // default kept
  EXPECT_NE(ErrorOf([] {
              ParseHyperParams("ppo", "n_stepz: 5\n", "cfg.yaml");
            }).find("cfg.yaml: unknown key 'n_stepz' for algorithm ppo; accepted:"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { ParseHyperParams("sac", "clip_range: 0.1\n", "c"); }).find("unknown key 'clip_range'"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] {
              ParseHyperParams("ppo", "n_steps: many\n", "c");
            }).find("key 'n_steps' must be an integer, got 'many'"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { ParseHyperParams("td3", "gamma: 1.5\n", "c"); }).find("gamma = 1.5 must be in [0, 1]"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { DefaultHyperParams("dqn"); }).find("unknown algorithm 'dqn'"), std::string::npos);
  const HyperParams sac = ParseHyperParams("sac", "ent_coef: 0.2\n", "c");
  EXPECT_FALSE(sac.auto_entropy);
  EXPECT_EQ(sac.ent_coef, 0.2);
  EXPECT_TRUE(ParseHyperParams("sac", "ent_coef: auto\n", "c").auto_entropy);
  // TRPO has sb3-contrib's defaults and its own keys, not PPO's.
  const HyperParams trpo = DefaultHyperParams("trpo");
  EXPECT_EQ(trpo.learning_rate, 1e-3);
  EXPECT_EQ(trpo.batch_size, 128);
  EXPECT_EQ(trpo.target_kl, 0.01);
  EXPECT_EQ(trpo.cg_max_steps, 15);
  EXPECT_EQ(ParseHyperParams("trpo", "target_kl: 0.05\n", "c").target_kl, 0.05);
  EXPECT_NE(ErrorOf([] { ParseHyperParams("trpo", "clip_range: 0.1\n", "c"); }).find("unknown key 'clip_range'"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { ParseHyperParams("ppo", "target_kl: 0.1\n", "c"); }).find("unknown key 'target_kl'"),
            std::string::npos);
  // The YAML writer round-trips.
  const HyperParams td3 = ParseHyperParams("td3", "hidden: [32]\npolicy_delay: 3\n", "c");
  const HyperParams back = ParseHyperParams("td3", HyperParamsYaml("td3", td3), "c");
  EXPECT_EQ(back.hidden, td3.hidden);
  EXPECT_EQ(back.policy_delay, 3);
  EXPECT_EQ(back.learning_rate, td3.learning_rate);
}

/// Tiny, fast settings per algorithm.
std::string TinyConfig(const std::string& algo) {
  if (algo == "ppo")
    return "n_steps: 64\nbatch_size: 32\nn_epochs: 2\nhidden: [8]\nnormalize_obs: true\nnormalize_reward: true\n";
  if (algo == "a2c") return "n_steps: 8\nhidden: [8]\nnormalize_obs: true\nlog_interval: 64\n";
  if (algo == "trpo") return "n_steps: 64\nbatch_size: 32\nn_critic_updates: 2\nhidden: [8]\nnormalize_obs: true\n";
  return "hidden: [8]\nbatch_size: 16\nlearning_starts: 50\nlog_interval: 64\n";
}

std::vector<CurvePoint> TrainTiny(const std::string& algo, uint64_t seed, const fs::path& dir, int64_t steps) {
  const auto env = MakeEnv("pendulum");
  TrainOptions opt;
  opt.algo = algo;
  opt.steps = steps;
  opt.seed = seed;
  opt.out = (dir / (algo + std::to_string(seed) + ".policy")).string();
  return Train(*env, ParseHyperParams(algo, TinyConfig(algo), "tiny"), opt).curve;
}

/// The policy of a tiny pendulum training run of `algo` written to `out`.
MlpPolicyData TinyPolicy(const std::string& algo, uint64_t seed, const std::string& out, int64_t steps) {
  const auto env = MakeEnv("pendulum");
  TrainOptions opt;
  opt.algo = algo;
  opt.steps = steps;
  opt.seed = seed;
  opt.out = out;
  Train(*env, ParseHyperParams(algo, TinyConfig(algo), "tiny"), opt);
  return LoadMlpPolicy(out, *env)->Data();
}

TEST(Train, SameSeedSameCurveForEveryAlgorithm) {
  const testing::ScopedTempDir tmp("train_test_determinism");
  const fs::path& dir = tmp.path();
  for (const std::string algo : {"ppo", "a2c", "trpo", "ddpg", "td3", "sac"}) {
    const auto a = TrainTiny(algo, 3, dir / "a", 256);
    const auto b = TrainTiny(algo, 3, dir / "b", 256);
    const auto c = TrainTiny(algo, 4, dir / "c", 256);
    ASSERT_EQ(a.size(), b.size()) << algo;
    ASSERT_GE(a.size(), 3u) << algo;
    bool differs = false;
    for (size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].steps, b[i].steps) << algo;
      EXPECT_EQ(a[i].episodes, b[i].episodes) << algo;
      EXPECT_EQ(a[i].gradient_steps, b[i].gradient_steps) << algo;
      if (!std::isnan(a[i].mean_return)) {
        EXPECT_EQ(a[i].mean_return, b[i].mean_return) << algo << " row " << i;
      }
      if (i < c.size() && !(a[i].mean_return == c[i].mean_return) && !std::isnan(a[i].mean_return)) differs = true;
    }
    EXPECT_TRUE(differs) << algo << ": another seed should give another curve";
    EXPECT_GT(a.back().gradient_steps, 0) << algo;
    // The written policy loads for the env.
    const auto env = MakeEnv("pendulum");
    const auto p = LoadMlpPolicy((dir / "a" / (algo + "3.policy")).string(), *env);
    EXPECT_EQ(p->Data().algorithm, algo);
    EXPECT_EQ(p->Data().training_steps, a.back().steps);
  }
}

TEST(Train, BehaviourCloningReproducesTheLqrAndWarmStartsPpo) {
  const testing::ScopedTempDir tmp("train_test_bc");
  const fs::path& dir = tmp.path();
  const auto env = MakeEnv("pendulum");
  const auto lqr = MakeBuiltinPolicy(*env, "lqr");
  const EnvSpec& spec = env->Spec();
  const double half = 0.5 * (spec.action_bounds.high[0] - spec.action_bounds.low[0]);
  TrainOptions opt;
  opt.algo = "bc";
  opt.steps = 20000;
  opt.seed = 1;
  opt.out = (dir / "clone.policy").string();
  opt.teacher = lqr.get();
  const HyperParams hp = ParseHyperParams("bc", "hidden: [32, 32]\nn_epochs: 20\n", "bc test");
  const TrainResult r = Train(*env, hp, opt);
  EXPECT_EQ(r.steps, 20000);
  EXPECT_LT(r.validation_mse, 1e-3);
  const auto clone = LoadMlpPolicy(opt.out, *env);
  EXPECT_EQ(clone->Data().algorithm, "bc");
  // Same actions as the LQR (within 5% of the action range) on states from the initial set.
  ActContext ctx;
  std::vector<double> obs(static_cast<size_t>(spec.ObsDim()));
  double worst = 0.0;
  for (int i = 0; i < 100; ++i) {
    auto e = env->Clone();
    e->Reset(StreamSeed(99, static_cast<uint64_t>(i)));
    e->Observe(obs);
    double a = 0.0, b = 0.0;
    lqr->Act(obs, std::span<double>(&a, 1), ctx);
    clone->Act(obs, std::span<double>(&b, 1), ctx);
    worst = std::max(worst, std::abs(a - b) / half);
  }
  EXPECT_LT(worst, 0.05);

  // PPO started from the clone: with a vanishing learning rate its policy is the clone's.
  TrainOptions ppo;
  ppo.algo = "ppo";
  ppo.steps = 64;
  ppo.seed = 2;
  ppo.out = (dir / "ppo.policy").string();
  const MlpPolicyData init = clone->Data();
  ppo.init_policy = &init;
  const HyperParams php =
      ParseHyperParams("ppo", "n_steps: 64\nbatch_size: 32\nhidden: [32, 32]\nlearning_rate: 1e-12\n", "ppo");
  Train(*env, php, ppo);
  const auto warm = LoadMlpPolicy(ppo.out, *env);
  for (size_t k = 0; k < init.weights.size(); ++k) {
    EXPECT_LT((warm->Data().weights[k] - init.weights[k]).cwiseAbs().maxCoeff(), 1e-6) << k;
  }
  // Misfits are input errors naming the fix.
  const HyperParams wide = ParseHyperParams("ppo", "n_steps: 64\nbatch_size: 32\nhidden: [64, 64]\n", "ppo");
  try {
    Train(*env, wide, ppo);
    ADD_FAILURE() << "a layer-size mismatch must be rejected";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("hidden"), std::string::npos) << e.what();
  }
  TrainOptions no_teacher = opt;
  no_teacher.teacher = nullptr;
  EXPECT_THROW(Train(*env, hp, no_teacher), InputError);
}

TEST(Train, OffPolicyActorsWarmStartFromTheirOwnKind) {
  const testing::ScopedTempDir tmp("train_test_offpolicy_init");
  const auto env = MakeEnv("pendulum");
  for (const std::string algo : {"ddpg", "td3", "sac"}) {
    TrainOptions first;
    first.algo = algo;
    first.steps = 128;
    first.seed = 4;
    first.out = tmp.File(algo + "_a.policy");
    Train(*env, ParseHyperParams(algo, TinyConfig(algo), "tiny"), first);
    const auto a = LoadMlpPolicy(first.out, *env);
    // A vanishing learning rate leaves the warm-started actor where it started.
    TrainOptions warm = first;
    warm.seed = 5;
    warm.out = tmp.File(algo + "_b.policy");
    const MlpPolicyData init = a->Data();
    warm.init_policy = &init;
    Train(*env, ParseHyperParams(algo, TinyConfig(algo) + "learning_rate: 1.0e-12\n", "tiny"), warm);
    const auto b = LoadMlpPolicy(warm.out, *env);
    ASSERT_EQ(b->Data().weights.size(), init.weights.size()) << algo;
    for (size_t k = 0; k < init.weights.size(); ++k) {
      EXPECT_LT((b->Data().weights[k] - init.weights[k]).cwiseAbs().maxCoeff(), 1e-5) << algo << " layer " << k;
    }
  }
  // A PPO policy (clipped output) does not fit a tanh-squashed actor.
  const MlpPolicyData clip = TinyPolicy("ppo", 1, tmp.File("ppo.policy"), 64);
  TrainOptions td3;
  td3.algo = "td3";
  td3.steps = 64;
  td3.out = tmp.File("td3.policy");
  td3.init_policy = &clip;
  EXPECT_THROW(Train(*env, ParseHyperParams("td3", TinyConfig("td3") + "normalize_obs: true\n", "tiny"), td3),
               InputError);
}

TEST(Train, DaggerDistilsTheTeacherOnTheStatesItLabels) {
  const testing::ScopedTempDir tmp("train_test_dagger");
  const auto env = MakeEnv("pendulum");
  const auto lqr = MakeBuiltinPolicy(*env, "lqr");
  const std::shared_ptr<const Policy> weak = ResolvePolicy("0.35*lqr", *env);
  TrainOptions opt;
  opt.steps = 6000;
  opt.seed = 3;
  opt.out = tmp.File("dagger.policy");
  opt.teacher = lqr.get();
  const HyperParams hp = ParseHyperParams("bc", "hidden: [32, 32]\nn_epochs: 20\n", "dagger test");
  DaggerOptions d;
  d.rounds = 2;
  std::vector<bool> had_student;
  d.driver = [&](std::shared_ptr<const Policy> student) -> std::shared_ptr<const Policy> {
    had_student.push_back(student != nullptr);
    return student ? student : weak;  // round 0 is driven by a weak controller, round 1 by the student
  };
  d.label_here = [](std::span<const double> obs, ActContext&) { return std::abs(obs[0]) > 0.02; };
  int64_t shown = 0;  // the progress display's count: every env step, batch by batch
  d.on_steps = [&shown](int64_t n) { shown += n; };
  const TrainResult r = DistillDagger(*env, hp, opt, d);
  EXPECT_EQ(had_student, (std::vector<bool>{false, true}));
  EXPECT_EQ(r.steps, 12000);  // env steps over both rounds
  EXPECT_EQ(shown, r.steps);
  EXPECT_LT(r.policy.training_steps, r.steps);  // only the states with |theta| > 0.02 are labelled
  EXPECT_GT(r.policy.training_steps, 1000);
  const auto student = LoadMlpPolicy(opt.out, *env);
  EXPECT_EQ(student->Data().algorithm, "dagger");
  const EnvSpec& spec = env->Spec();
  const double half = 0.5 * (spec.action_bounds.high[0] - spec.action_bounds.low[0]);
  ActContext ctx;
  std::vector<double> obs(2);
  double worst = 0.0;
  for (int i = 0; i < 100; ++i) {  // the teacher's actions on labelled-like states of the initial set
    auto e = env->Clone();
    e->Reset(StreamSeed(99, static_cast<uint64_t>(i)));
    e->Observe(obs);
    if (std::abs(obs[0]) <= 0.02) continue;
    double a = 0.0, b = 0.0;
    lqr->Act(obs, std::span<double>(&a, 1), ctx);
    student->Act(obs, std::span<double>(&b, 1), ctx);
    worst = std::max(worst, std::abs(a - b) / half);
  }
  EXPECT_LT(worst, 0.05);
  // The filter sees the episode's context with its step (a shield's flight limit counts in it):
  // labelling the first 5 steps of each episode labels 5 states per episode.
  d.label_here = [](std::span<const double>, ActContext& ctx) { return ctx.step >= 0 && ctx.step < 5; };
  const TrainResult first5 = DistillDagger(*env, hp, opt, d);
  EXPECT_GT(first5.episodes, 12000 / 200);  // more than 200-step episodes would be: the weak driver falls
  EXPECT_EQ(first5.policy.training_steps, 5 * first5.episodes);
  // A filter that labels nothing leaves nothing to fit: an input error, not a crash.
  d.label_here = [](std::span<const double>, ActContext&) { return false; };
  EXPECT_THROW(DistillDagger(*env, hp, opt, d), InputError);
}

TEST(Train, DaggerGivesTheSameStudentAtAnyThreadCount) {
  const testing::ScopedTempDir tmp("train_test_dagger_threads");
  const auto env = MakeEnv("pendulum");
  const auto lqr = MakeBuiltinPolicy(*env, "lqr");
  const std::shared_ptr<const Policy> weak = ResolvePolicy("0.35*lqr", *env);
  const HyperParams hp = ParseHyperParams("bc", "hidden: [16]\nn_epochs: 5\naction_noise: 0.2\n", "dagger test");
  std::vector<MlpPolicyData> students;
  std::vector<std::string> curves;
  for (const int threads : {1, 2}) {
    TrainOptions opt;
    opt.steps = 1500;  // not a multiple of the 200-step horizon: the last episode of a round is cut
    opt.seed = 8;
    opt.out = tmp.File("dagger" + std::to_string(threads) + ".policy");
    opt.teacher = lqr.get();
    DaggerOptions d;
    d.rounds = 2;
    d.threads = threads;
    d.driver = [&](std::shared_ptr<const Policy> student) { return student ? student : weak; };
    d.label_here = [](std::span<const double> obs, ActContext&) { return std::abs(obs[0]) > 0.02; };
    const TrainResult r = DistillDagger(*env, hp, opt, d);
    EXPECT_EQ(r.steps, 3000);
    students.push_back(LoadMlpPolicy(opt.out, *env)->Data());
    curves.push_back(ReadFile(opt.out + ".curve.csv"));
  }
  for (size_t i = 1; i < students.size(); ++i) {
    EXPECT_EQ(curves[i], curves[0]) << i;
    EXPECT_EQ(students[i].training_steps, students[0].training_steps);
    for (size_t k = 0; k < students[0].weights.size(); ++k) EXPECT_EQ(students[i].weights[k], students[0].weights[k]);
  }
}

/// DAgger on the pendulum from `out`'s checkpoint if `resume`: the LQR labels the states where
/// `label_here`, round 0 driven by the weakened LQR; throws after the checkpoint of round
/// `stop_after` (-1: never).
TrainResult PendulumDagger(const HyperParams& hp, const std::string& out, int64_t steps, int rounds, bool resume,
                           int stop_after, std::function<bool(std::span<const double>, ActContext&)> label_here) {
  const auto env = MakeEnv("pendulum");
  const auto lqr = MakeBuiltinPolicy(*env, "lqr");
  const std::shared_ptr<const Policy> weak = ResolvePolicy("0.35*lqr", *env);
  TrainOptions opt;
  opt.steps = steps;
  opt.seed = 4;
  opt.out = out;
  opt.resume = resume;
  opt.teacher = lqr.get();
  DaggerOptions d;
  d.rounds = rounds;
  d.driver = [&](std::shared_ptr<const Policy> student) { return student ? student : weak; };
  d.label_here = std::move(label_here);
  d.on_checkpoint = [&](int done) {
    if (done == stop_after) throw std::runtime_error("stopped");
  };
  return DistillDagger(*env, hp, opt, d);
}

// A run stopped after a round's checkpoint and resumed ends with the files of an uninterrupted
// run: the same labels, curve, student and counters (random initial weights each round, so
// torch's generator must be restored too).
TEST(Train, DaggerResumedAfterARoundGivesTheUninterruptedStudent) {
  const testing::ScopedTempDir tmp("train_test_dagger_resume");
  const HyperParams hp = ParseHyperParams("bc", "hidden: [16]\nn_epochs: 4\naction_noise: 0.2\n", "dagger test");
  const auto run = [&](const std::string& name, bool resume, int stop_after) {
    return PendulumDagger(hp, tmp.File(name + ".policy"), 1200, 3, resume, stop_after,
                          [](std::span<const double> obs, ActContext&) { return std::abs(obs[0]) > 0.02; });
  };
  const TrainResult whole = run("whole", false, -1);
  EXPECT_FALSE(std::filesystem::exists(tmp.File("whole.policy.ckpt")));  // removed at the end
  for (const int stop : {1, 2}) {
    const std::string name = "cut" + std::to_string(stop);
    EXPECT_THROW(run(name, true, stop), std::runtime_error);
    ASSERT_TRUE(std::filesystem::exists(tmp.File(name + ".policy.ckpt")));
    ASSERT_TRUE(std::filesystem::exists(tmp.File(name + ".policy.ckpt.round" + std::to_string(stop - 1) + ".policy")));
    const TrainResult resumed = run(name, true, -1);
    EXPECT_EQ(resumed.start_steps, stop * 1200);
    EXPECT_EQ(resumed.gradient_steps, whole.gradient_steps);
    EXPECT_EQ(resumed.validation_mse, whole.validation_mse);
    EXPECT_EQ(ReadFile(tmp.File(name + ".policy.curve.csv")), ReadFile(tmp.File("whole.policy.curve.csv")));
    const MlpPolicyData a = ReadMlpPolicy(tmp.File(name + ".policy")), b = ReadMlpPolicy(tmp.File("whole.policy"));
    EXPECT_EQ(a.training_steps, b.training_steps);
    ASSERT_EQ(a.weights.size(), b.weights.size());
    for (size_t k = 0; k < a.weights.size(); ++k) EXPECT_EQ(a.weights[k], b.weights[k]) << k;
    EXPECT_FALSE(std::filesystem::exists(tmp.File(name + ".policy.ckpt")));
  }
}

// A checkpoint whose curve is longer than an HDF5 attribute holds (64 KiB; here 2000 epochs a
// round) is written and resumed like a short one.
TEST(Train, DaggerCheckpointKeepsACurveLongerThanAnAttributeHolds) {
  const testing::ScopedTempDir tmp("train_test_dagger_long_curve");
  const HyperParams hp = ParseHyperParams("bc", "hidden: [4]\nn_epochs: 2000\n", "dagger test");
  const auto run = [&](const std::string& name, int stop_after) {
    return PendulumDagger(hp, tmp.File(name + ".policy"), 200, 2, true, stop_after,
                          [](std::span<const double>, ActContext&) { return true; });
  };
  run("whole", -1);
  EXPECT_THROW(run("cut", 1), std::runtime_error);
  ASSERT_TRUE(std::filesystem::exists(tmp.File("cut.policy.ckpt")));
  EXPECT_EQ(run("cut", -1).start_steps, 200);
  const std::string curve = ReadFile(tmp.File("whole.policy.curve.csv"));
  EXPECT_GT(curve.size(), 65536u);
  EXPECT_EQ(ReadFile(tmp.File("cut.policy.curve.csv")), curve);
}

TEST(Train, DaggerStudentStartsFromTheInitialPolicy) {
  const testing::ScopedTempDir tmp("train_test_dagger_init");
  const auto env = MakeEnv("pendulum");
  const MlpPolicyData init = TinyPolicy("sac", 4, tmp.File("sac.policy"), 128);
  // Imitating itself, the initial student is already exact (epoch 0, float rounding only):
  // every later epoch moves away from it, so the result is the initial policy, squash and all.
  TrainOptions opt;
  opt.steps = 1000;
  opt.seed = 2;
  opt.out = tmp.File("student.policy");
  const MlpPolicy teacher(init);
  opt.teacher = &teacher;
  opt.init_policy = &init;
  DaggerOptions d;
  d.rounds = 1;
  const HyperParams hp =
      ParseHyperParams("bc", "hidden: [8]\nactivation: relu\nn_epochs: 3\nnormalize_obs: false\n", "dagger test");
  const TrainResult r = DistillDagger(*env, hp, opt, d);
  EXPECT_LT(r.validation_mse, 1e-10);
  const MlpPolicyData student = LoadMlpPolicy(opt.out, *env)->Data();
  EXPECT_EQ(student.squash, OutputSquash::kTanh);
  ASSERT_EQ(student.weights.size(), init.weights.size());
  for (size_t k = 0; k < init.weights.size(); ++k) EXPECT_EQ(student.weights[k], init.weights[k]) << k;
  EXPECT_NE(ReadFile(opt.out + ".curve.csv").find("\n0,0,"), std::string::npos);  // round 0, epoch 0
  // The same for a clipped policy whose raw outputs lie far outside [-1, 1] (its last layer
  // scaled by 50): the error is the clipped action's, so it is still exact.
  MlpPolicyData loud = TinyPolicy("ppo", 1, tmp.File("ppo.policy"), 64);
  loud.weights.back() *= 50.0F;
  loud.biases.back().array() += 30.0F;
  const MlpPolicy loud_teacher(loud);
  TrainOptions clip = opt;
  clip.out = tmp.File("clip_student.policy");
  clip.teacher = &loud_teacher;
  clip.init_policy = &loud;
  const TrainResult rc =
      DistillDagger(*env, ParseHyperParams("bc", "hidden: [8]\nn_epochs: 3\nnormalize_obs: true\n", "t"), clip, d);
  EXPECT_LT(rc.validation_mse, 1e-10);
  EXPECT_EQ(LoadMlpPolicy(clip.out, *env)->Data().weights.back(), loud.weights.back());
  // An initial student that does not fit is an input error naming the fix.
  try {
    DistillDagger(*env, ParseHyperParams("bc", "hidden: [8]\nactivation: relu\nnormalize_obs: true\n", "dagger test"),
                  opt, d);
    ADD_FAILURE() << "a normalisation mismatch must be rejected";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("normalize_obs: false"), std::string::npos) << e.what();
  }
  EXPECT_THROW(DistillDagger(
                   *env, ParseHyperParams("bc", "hidden: [16]\nactivation: relu\nnormalize_obs: false\n", "t"), opt, d),
               InputError);
}

std::string CurveWithoutWall(const std::string& path) {
  std::ifstream in(path);
  std::string line, out;
  while (std::getline(in, line)) out += line.substr(0, line.rfind(',')) + "\n";
  return out;
}

TEST(Train, KilledRunResumesFromItsCheckpoint) {
  const testing::ScopedTempDir tmp("train_test_resume");
  const fs::path& dir = tmp.path();
  for (const std::string algo : {"ppo", "sac"}) {
    const std::string cfg = (dir / (algo + ".yaml")).string();
    std::ofstream(cfg) << TinyConfig(algo) << "checkpoint_interval: 128\n";
    const std::string full = (dir / (algo + "_full.policy")).string();
    const std::string part = (dir / (algo + "_part.policy")).string();
    const std::string common = "train --env pendulum --algo " + algo + " --steps 512 --seed 7 --quiet --config " + cfg;
    auto r = testing::RunCli(common + " --out " + full);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    // Killed right after its second checkpoint (step 256 of 512).
    r = testing::RunCli(common + " --out " + part + " --abort-after-checkpoints 2");
    ASSERT_EQ(r.exit_code, 3) << r.err;
    ASSERT_TRUE(fs::exists(part + ".ckpt"));
    EXPECT_FALSE(fs::exists(part + ".ckpt.tmp"));
    const std::string before = CurveWithoutWall(part + ".curve.csv");
    EXPECT_EQ(CurveWithoutWall(full + ".curve.csv").substr(0, before.size()), before);
    r = testing::RunCli(common + " --out " + part + " --resume");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(CurveWithoutWall(part + ".curve.csv"), CurveWithoutWall(full + ".curve.csv")) << algo;
    // Same final weights: identical actions.
    const auto env = MakeEnv("pendulum");
    const auto pf = LoadMlpPolicy(full, *env), pp = LoadMlpPolicy(part, *env);
    ActContext ctx;
    double af = 0, ap = 0;
    const double o[2] = {0.1, -0.2};
    pf->Act(o, std::span<double>(&af, 1), ctx);
    pp->Act(o, std::span<double>(&ap, 1), ctx);
    EXPECT_EQ(af, ap) << algo;
  }
}

TEST(Train, CliTrainsAndRollsOutAndRejectsBadInput) {
  const testing::ScopedTempDir tmp("train_test_cli");
  const fs::path& dir = tmp.path();
  const std::string out = (dir / "p.policy").string();
  const std::string cfg = (dir / "hp.yaml").string();
  std::ofstream(cfg) << TinyConfig("ppo");
  auto r = testing::RunCli("train --env pendulum --algo ppo --steps 128 --seed 1 --config " + cfg + " --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("env steps/s"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("mean return"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(out + ".hp.yaml"));
  r = testing::RunCli("rollout --env pendulum --policy " + out + " --episodes 2 --quiet");
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("ppo on pendulum, 128 steps"), std::string::npos) << r.out;
  std::ofstream(dir / "bad.yaml") << "n_stepz: 5\n";
  r = testing::RunCli("train --env pendulum --algo ppo --steps 10 --out " + out + " --config " +
                      (dir / "bad.yaml").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("unknown key 'n_stepz'"), std::string::npos) << r.err;
  r = testing::RunCli("train --env pendulum --algo dqn --steps 10 --out " + out);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("unknown algorithm 'dqn'"), std::string::npos) << r.err;
  r = testing::RunCli("train --env pendulum --algo ppo --steps 10 --out " + (dir / "nope.policy").string() +
                      " --resume");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("does not exist"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace advshield::learn
