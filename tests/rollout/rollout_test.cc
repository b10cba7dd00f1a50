#include "advshield/rollout/rollout.h"

#include <gtest/gtest.h>

#include <atomic>

#include "advshield/core/error.h"
#include "advshield/envs/registry.h"

namespace advshield {
namespace {

std::vector<EpisodeResult> RunBatch(const std::string& env_name, const std::string& policy_name, int threads,
                                    int64_t episodes = 64, RolloutOptions ro = {}) {
  const auto env = MakeEnv(env_name);
  const auto policy = ResolvePolicy(policy_name, *env);
  const Spec spec = Spec::Parse(env->Spec().default_spec, env->Spec().variables);
  BatchOptions opts;
  opts.episodes = episodes;
  opts.seed = 77;
  opts.threads = threads;
  opts.rollout = ro;
  return RunEpisodes(*env, *policy, spec, opts);
}

TEST(Rollout, IdenticalForOneAndTwoThreads) {
  for (const std::string policy : {"random", "lqr"}) {
    const auto a = RunBatch("car-platoon-4", policy, 1);
    const auto b = RunBatch("car-platoon-4", policy, 2);
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].ret, b[i].ret);
      EXPECT_EQ(a[i].min_robustness, b[i].min_robustness);
      EXPECT_EQ(a[i].steps, b[i].steps);
      EXPECT_EQ(a[i].final_state, b[i].final_state);
    }
  }
}

TEST(Rollout, RandomPolicyEpisodesDifferButRepeat) {
  const auto a = RunBatch("pendulum", "random", 1, 4);
  const auto b = RunBatch("pendulum", "random", 1, 4);
  EXPECT_NE(a[0].ret, a[1].ret);
  EXPECT_EQ(a[0].ret, b[0].ret);
}

// Every call sees the step it decides and the steps the episode has left (it included).
TEST(Rollout, TheContextCountsTheStepsLeft) {
  struct Recorder final : Policy {
    Recorder(int n, int m) : n_(n), m_(m) {}
    int ObsDim() const override { return n_; }
    int ActionDim() const override { return m_; }
    std::string Describe() const override { return "recorder"; }
    void Act(std::span<const double>, std::span<double> action, ActContext& ctx) const override {
      for (double& a : action) a = 0.0;
      seen.emplace_back(ctx.step, ctx.steps_left);
    }
    int n_, m_;
    mutable std::vector<std::pair<int64_t, int64_t>> seen;
  };
  const auto env = MakeEnv("pendulum");
  const Spec spec = Spec::Parse(env->Spec().default_spec, env->Spec().variables);
  Recorder policy(env->Spec().ObsDim(), env->Spec().ActionDim());
  env->Reset(3);
  ActContext ctx;
  RolloutOptions ro;
  ro.steps = 7;
  RolloutWorkspace work(env->Spec());
  RunEpisode(*env, policy, spec, ro, ctx, work);
  ASSERT_EQ(policy.seen.size(), 7u);
  for (int64_t t = 0; t < 7; ++t) EXPECT_EQ(policy.seen[static_cast<size_t>(t)], std::make_pair(t, 7 - t));
}

TEST(Rollout, StopAtViolationEndsAtFirstUnsafeState) {
  RolloutOptions ro;
  ro.stop_at_violation = true;
  ro.record = true;
  const auto full = RunBatch("pendulum", "zero", 1, 8, RolloutOptions{.record = true});
  const auto cut = RunBatch("pendulum", "zero", 1, 8, ro);
  for (size_t i = 0; i < full.size(); ++i) {
    ASSERT_FALSE(full[i].safe);  // the zero-torque pendulum falls
    EXPECT_EQ(cut[i].first_violation, full[i].first_violation);
    EXPECT_EQ(cut[i].steps, full[i].first_violation);
    EXPECT_EQ(full[i].steps, 200);
    EXPECT_LE(cut[i].trajectory->robustness[cut[i].steps], 0.0);
    EXPECT_GT(cut[i].trajectory->robustness.head(cut[i].steps).minCoeff(), 0.0);
    // Robustness of the recorded states is the default spec at those states.
    const RowMat& s = cut[i].trajectory->states;
    const double r0 = std::min({0.5 - s(0, 0), s(0, 0) + 0.5, 0.5 - s(0, 1), s(0, 1) + 0.5});
    EXPECT_DOUBLE_EQ(cut[i].trajectory->robustness[0], r0);
  }
}

TEST(Rollout, InitStateIsUsedAndCheckedAndCallbackCounts) {
  const auto env = MakeEnv("pendulum");
  const auto policy = ResolvePolicy("zero", *env);
  const Spec spec = Spec::Parse(env->Spec().default_spec, env->Spec().variables);
  BatchOptions opts;
  opts.episodes = 3;
  opts.init_state = std::vector<double>{0.0, 0.0};
  std::atomic<int> done{0};
  opts.on_episode_done = [&] { ++done; };
  const auto r = RunEpisodes(*env, *policy, spec, opts);
  EXPECT_EQ(done.load(), 3);
  for (const auto& e : r) {
    EXPECT_TRUE(e.safe);  // the upright equilibrium stays put
    EXPECT_DOUBLE_EQ(e.min_robustness, 0.5);
    EXPECT_DOUBLE_EQ(e.ret, 0.0);
  }
  opts.init_state = std::vector<double>{0.0};
  EXPECT_THROW(RunEpisodes(*env, *policy, spec, opts), InputError);
}

TEST(Rollout, PolicyDimensionMismatchIsReported) {
  const auto env = MakeEnv("pendulum");
  const auto other = MakeEnv("car-platoon-4");
  const auto policy = ResolvePolicy("lqr", *other);
  try {
    CheckPolicyFits(*policy, env->Spec(), "lqr");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("7 observations to 4 actions"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ResolvePolicy("nonsense", *env), InputError);
}

}  // namespace
}  // namespace advshield

namespace advshield {
namespace {

TEST(ScaledPolicy, MultipliesTheInnerActions) {
  const auto env = MakeEnv("pendulum");
  const auto full = ResolvePolicy("lqr", *env);
  const auto half = ResolvePolicy("0.5*lqr", *env);
  ActContext ctx;
  std::vector<double> obs{0.01, -0.02}, a(1), b(1);
  full->Act(obs, a, ctx);
  half->Act(obs, b, ctx);
  EXPECT_DOUBLE_EQ(b[0], 0.5 * a[0]);
  EXPECT_NE(half->Describe().find("0.5 x [lqr"), std::string::npos);
  EXPECT_THROW(ResolvePolicy("abc*lqr", *env), InputError);
  EXPECT_THROW(ResolvePolicy("0.5*nothing", *env), InputError);
}

}  // namespace
}  // namespace advshield
