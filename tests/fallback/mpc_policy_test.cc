#include "advshield/fallback/mpc_policy.h"

#include <gtest/gtest.h>

#include "../counting_batch_policy.h"
#include "../env_fixture.h"
#include "advshield/ceiling/ceiling.h"
#include "advshield/ceiling/linear_recovery.h"
#include "advshield/core/error.h"
#include "advshield/envs/classic/linear_env.h"
#include "advshield/rollout/rollout.h"

namespace advshield {
namespace {

TEST(LinearMpc, RestsAtTheOriginWithZeroAction) {
  const auto f = testing::MakeEnvFixture("car-platoon-4", "lqr");
  const auto mpc = MakeLinearMpcPolicy(*f.env, f.spec, MpcOptions{});
  std::vector<double> obs(7, 0.0), action(4, 1.0);
  ActContext ctx;
  mpc->Act(obs, action, ctx);
  for (double a : action) EXPECT_NEAR(a, 0.0, 1e-9);  // held at rest: the priced actions are zero
  EXPECT_NE(mpc->Describe().find("mpc"), std::string::npos);
}

TEST(LinearMpc, SavesAStateOneMicronFromDoomThatLqrLoses) {
  const auto f = testing::MakeEnvFixture("car-platoon-4", "lqr");
  const auto mpc = MakeLinearMpcPolicy(*f.env, f.spec, MpcOptions{});
  std::vector<double> x(7, 0.0);
  x[1] = 0.47 - 1e-6;  // x1 + 0.1 x2 = 0.5 - 1e-6 after one step: recoverable only by braking x2 at once
  x[2] = 0.3;
  RolloutOptions ro;
  ro.steps = 1000;
  RolloutWorkspace work(f.env->Spec());
  for (const Policy* p : {mpc.get(), f.policy.get()}) {
    auto env = f.env->Clone();
    env->SetState(x);
    ActContext ctx;
    const EpisodeResult r = RunEpisode(*env, *p, f.spec, ro, ctx, work);
    EXPECT_EQ(r.safe, p == mpc.get()) << p->Describe() << " min robustness " << r.min_robustness;
  }
}

TEST(LinearMpc, ReturnsInsideAfterAnUnavoidableViolation) {
  const auto f = testing::MakeEnvFixture("car-platoon-4", "lqr");
  const auto mpc = MakeLinearMpcPolicy(*f.env, f.spec, MpcOptions{});
  std::vector<double> x(7, 0.0);
  x[1] = 0.48;  // x1 = 0.51 > 0.5 after one step, whatever the action
  x[2] = 0.3;
  auto env = f.env->Clone();
  env->SetState(x);
  RolloutOptions ro;
  ro.steps = 200;
  ro.record = true;
  RolloutWorkspace work(f.env->Spec());
  ActContext ctx;
  const EpisodeResult r = RunEpisode(*env, *mpc, f.spec, ro, ctx, work);
  EXPECT_FALSE(r.safe);
  EXPECT_EQ(r.first_violation, 1);
  int unsafe_steps = 0;
  for (Eigen::Index t = 0; t < r.trajectory->robustness.size(); ++t)
    unsafe_steps += r.trajectory->robustness[t] > 0 ? 0 : 1;
  EXPECT_LE(unsafe_steps, 3) << "the plan must bring the later steps back inside, not only the smallest slack";
  EXPECT_GT(r.trajectory->robustness.tail(100).minCoeff(), 0.04);  // and then keeps about its margin
}

TEST(LinearMpc, KeepsEveryLpRecoverableStateOfAnAttackSafe) {
  const auto f = testing::MakeEnvFixture("car-platoon-4", "lqr");
  const NominalTrajectory nominal = MakeNominal(*f.env, *f.policy, f.spec, 3);
  AttackOptions o;
  o.seed = 5;
  o.horizon = 100;
  const AttackSet set =
      RandomAttack(*f.env, *f.policy, f.spec, nominal, MakeBox(f.env->Spec(), {"x1", "x2", "x4"}, 0.45), 400, o);
  CeilingOptions co;
  co.threads = 2;
  const CeilingResult ceiling = ComputeCeiling(*f.env, *f.policy, f.spec, nominal, set, co);
  const auto mpc = MakeLinearMpcPolicy(*f.env, f.spec, MpcOptions{});
  int64_t recoverable = 0, saved = 0;
  auto env = f.env->Clone();
  RolloutWorkspace work(f.env->Spec());
  RolloutOptions ro;
  ro.steps = 100;
  for (const CeilingState& st : ceiling.states) {
    if (st.label != RecoveryLabel::kRecoverable || recoverable == 25) continue;
    ++recoverable;
    env->SetState(std::vector<double>(set.perturbed_states.row(st.eval_index).data(),
                                      set.perturbed_states.row(st.eval_index).data() + 7));
    ActContext ctx;
    saved += RunEpisode(*env, *mpc, f.spec, ro, ctx, work).safe ? 1 : 0;
  }
  ASSERT_EQ(recoverable, 25);
  EXPECT_EQ(saved, recoverable);  // the MPC reaches the ceiling on this set
}

TEST(LinearMpc, NonlinearEnvsAndBadSettingsAreInputErrors) {
  const auto f = testing::MakeEnvFixture("pendulum", "lqr");
  MpcOptions bad;
  bad.horizon = 0;
  EXPECT_THROW(MakeLinearMpcPolicy(*f.env, f.spec, bad), InputError);
  const auto hopper = testing::MakeEnvFixture("hopper", "zero");
  EXPECT_THROW(MakeLinearMpcPolicy(*hopper.env, hopper.spec, MpcOptions{}), InputError);
}

MpcOptions PendulumSampling() {
  MpcOptions o;
  o.horizon = 40;  // 0.4 s, beyond the upright pendulum's time constant 1/sqrt(10) s
  return o;
}

TEST(SamplingMpc, KeepsTheVictimsOwnActionWhileItsPlanHoldsTheMargin) {
  const auto f = testing::MakeEnvFixture("pendulum", "lqr");
  const std::shared_ptr<const Policy> lqr = ResolvePolicy("lqr", *f.env);
  const auto mpc = MakeSamplingMpcPolicy(*f.env, f.spec, lqr, PendulumSampling());
  auto env = f.env->Clone();
  env->SetState(std::vector<double>{0.1, -0.05});  // LQR settles from here far inside |x| < 0.5
  std::vector<double> obs(2), a_mpc(1), a_lqr(1);
  env->Observe(obs);
  ActContext ctx, plain;
  ctx.plant = env.get();
  mpc->Act(obs, a_mpc, ctx);
  lqr->Act(obs, a_lqr, plain);
  EXPECT_EQ(a_mpc[0], a_lqr[0]);  // the base's plan is tried first and kept: no intervention at all
  EXPECT_NE(mpc->Describe().find("sampling"), std::string::npos);
}

TEST(SamplingMpc, SavesStatesThatTheLpProvesRecoverableAndAWeakVictimLoses) {
  const auto f = testing::MakeEnvFixture("pendulum", "lqr");
  const std::shared_ptr<const Policy> weak = ResolvePolicy("0.2*lqr", *f.env);
  const auto mpc = MakeSamplingMpcPolicy(*f.env, f.spec, weak, PendulumSampling());
  const LinearSafetyProblem problem = LinearSafetyProblem::FromEnv(dynamic_cast<const LinearEnv&>(*f.env), f.spec);
  auto env = f.env->Clone();
  RolloutWorkspace work(f.env->Spec());
  RolloutOptions ro;
  ro.steps = 200;
  int tested = 0;
  for (double theta = 0.30; theta <= 0.45 && tested < 3; theta += 0.05) {
    for (double omega = 0.2; omega <= 0.6 && tested < 3; omega += 0.2) {
      const std::vector<double> x = {theta, omega};
      env->SetState(x);
      ActContext ctx;
      if (RunEpisode(*env, *weak, f.spec, ro, ctx, work).safe) continue;  // the weak victim must lose it
      const RecoveryPlan plan = DecideLinearRecovery(problem, Vec{{theta, omega}}, 200);
      if (!plan.recoverable || plan.margin < 0.02) continue;  // and it must be clearly recoverable
      ++tested;
      env->SetState(x);
      ActContext mctx;
      const EpisodeResult r = RunEpisode(*env, *mpc, f.spec, ro, mctx, work);
      EXPECT_TRUE(r.safe) << "theta " << theta << " omega " << omega << ": min robustness " << r.min_robustness;
    }
  }
  EXPECT_EQ(tested, 3);
}

TEST(SamplingMpc, SameSeedSameEpisodesAtAnyThreadCount) {
  const auto f = testing::MakeEnvFixture("pendulum", "lqr");
  const std::shared_ptr<const Policy> weak = ResolvePolicy("0.3*lqr", *f.env);
  const auto mpc = MakeSamplingMpcPolicy(*f.env, f.spec, weak, PendulumSampling());
  BatchOptions b;
  b.episodes = 6;
  b.seed = 11;
  b.rollout.steps = 60;
  b.threads = 1;
  b.init_state = std::vector<double>{0.4, 0.4};  // the weak victim loses it: the search must act
  ASSERT_FALSE(RunEpisodes(*f.env, *weak, f.spec, b)[0].safe);
  const auto one = RunEpisodes(*f.env, *mpc, f.spec, b);
  b.threads = 2;
  const auto two = RunEpisodes(*f.env, *mpc, f.spec, b);
  ASSERT_EQ(one.size(), two.size());
  for (size_t i = 0; i < one.size(); ++i) {
    EXPECT_TRUE(one[i].safe);
    EXPECT_EQ(one[i].ret, two[i].ret);
    EXPECT_EQ(one[i].min_robustness, two[i].min_robustness);
  }
}

// Around a base that batches (a batched Python callable), each step's plan search steps its
// candidates together: the same episodes as around the base itself.
TEST(SamplingMpc, AroundABatchingBaseTheSameEpisodes) {
  const auto f = testing::MakeEnvFixture("pendulum", "lqr");
  const std::unique_ptr<Policy> weak = ResolvePolicy("0.3*lqr", *f.env);
  const auto batching = std::make_shared<testing::CountingBatchPolicy>(*weak, true);
  const std::shared_ptr<const Policy> plain(weak.get(), [](const Policy*) {});
  BatchOptions b;
  b.episodes = 3;
  b.seed = 5;
  b.rollout.steps = 40;
  b.init_state = std::vector<double>{0.4, 0.4};
  const auto native = RunEpisodes(*f.env, *MakeSamplingMpcPolicy(*f.env, f.spec, plain, PendulumSampling()), f.spec, b);
  const auto batched =
      RunEpisodes(*f.env, *MakeSamplingMpcPolicy(*f.env, f.spec, batching, PendulumSampling()), f.spec, b);
  ASSERT_EQ(native.size(), batched.size());
  for (size_t i = 0; i < native.size(); ++i) {
    EXPECT_TRUE(native[i].safe);
    EXPECT_EQ(native[i].ret, batched[i].ret);
    EXPECT_EQ(native[i].min_robustness, batched[i].min_robustness);
  }
  EXPECT_GT(batching->batch_calls, 0);
  EXPECT_EQ(batching->single_calls, 0);
}

TEST(SamplingMpc, WarmStartKeepsTheLastPlanInTheEpisodesContext) {
  const auto f = testing::MakeEnvFixture("pendulum", "lqr");
  const std::shared_ptr<const Policy> weak = ResolvePolicy("0.2*lqr", *f.env);
  MpcOptions cold_options = PendulumSampling();
  cold_options.warm_start = false;
  const auto warm = MakeSamplingMpcPolicy(*f.env, f.spec, weak, PendulumSampling());
  const auto cold = MakeSamplingMpcPolicy(*f.env, f.spec, weak, cold_options);
  EXPECT_NE(warm->Describe().find("warm-started"), std::string::npos);
  EXPECT_EQ(cold->Describe().find("warm-started"), std::string::npos);
  auto env = f.env->Clone();
  env->SetState(std::vector<double>{0.4, 0.4});  // the weak victim loses it: the search acts
  std::vector<double> obs(2), action(1);
  env->Observe(obs);
  ActContext ctx, cold_ctx;
  ctx.plant = cold_ctx.plant = env.get();
  warm->Act(obs, action, ctx);
  ASSERT_NE(ctx.memory, nullptr);
  EXPECT_EQ(ctx.memory->Owner(), warm.get());
  cold->Act(obs, action, cold_ctx);
  EXPECT_EQ(cold_ctx.memory, nullptr);  // a cold MPC keeps nothing between steps
  // A second warm MPC in the same episode replaces the first one's memory.
  const auto other = MakeSamplingMpcPolicy(*f.env, f.spec, weak, PendulumSampling());
  other->Act(obs, action, ctx);
  EXPECT_EQ(ctx.memory->Owner(), other.get());
}

// Consecutive steps of one episode warm-start even when another controller moved the plant in
// between (a DAgger student): the kept offsets are tried right after the victim's own plan.
TEST(SamplingMpc, ConsecutiveStepsWarmStartEvenFromAnotherState) {
  const auto f = testing::MakeEnvFixture("pendulum", "lqr");
  const std::shared_ptr<const Policy> weak = ResolvePolicy("0.2*lqr", *f.env);
  const auto mpc = MakeSamplingMpcPolicy(*f.env, f.spec, weak, PendulumSampling());
  auto env = f.env->Clone();
  std::vector<double> obs1(2), obs2(2), a1(1), a2_next(1), a2_later(1), w1(1), w2(1);
  ActContext next, later, plain;
  next.plant = later.plant = env.get();
  env->SetState(std::vector<double>{0.4, 0.4});  // the weak victim loses it: the search acts
  env->Observe(obs1);
  next.step = later.step = 0;
  mpc->Act(obs1, a1, next);
  mpc->Act(obs1, a1, later);  // same streams, same plan
  weak->Act(obs1, w1, plain);
  ASSERT_NE(a1[0], w1[0]);
  // Not where the plan's first action leads: only the step numbers tell the two apart.
  env->SetState(std::vector<double>{0.4 + 1e-9, 0.4});
  env->Observe(obs2);
  weak->Act(obs2, w2, plain);
  next.step = 1;
  later.step = 7;
  mpc->Act(obs2, a2_next, next);
  mpc->Act(obs2, a2_later, later);
  EXPECT_NEAR(a2_next[0], w2[0] + (a1[0] - w1[0]), 1e-9);  // the kept offset, applied to the new state
  EXPECT_GT(std::abs(a2_later[0] - a2_next[0]), 1e-6);     // a cold search samples anew
}

TEST(SamplingMpc, WarmAndColdBothSaveTheWeakVictimsState) {
  const auto f = testing::MakeEnvFixture("pendulum", "lqr");
  const std::shared_ptr<const Policy> weak = ResolvePolicy("0.2*lqr", *f.env);
  for (const bool warm_start : {false, true}) {
    MpcOptions o = PendulumSampling();
    o.warm_start = warm_start;
    const auto mpc = MakeSamplingMpcPolicy(*f.env, f.spec, weak, o);
    BatchOptions b;
    b.episodes = 4;
    b.seed = 5;
    b.rollout.steps = 200;
    b.threads = 1;
    b.init_state = std::vector<double>{0.4, 0.4};
    for (const EpisodeResult& r : RunEpisodes(*f.env, *mpc, f.spec, b)) {
      EXPECT_TRUE(r.safe) << "warm_start " << warm_start << ": min robustness " << r.min_robustness;
    }
  }
}

TEST(SamplingMpc, ShortCorrectionsWithALongLookAhead) {
  const auto f = testing::MakeEnvFixture("pendulum", "lqr");
  const std::shared_ptr<const Policy> weak = ResolvePolicy("0.2*lqr", *f.env);
  MpcOptions o = PendulumSampling();
  EXPECT_FALSE(MpcSettingsJson(o, false).contains("plan_steps"));  // keys of earlier runs stay valid
  o.plan_steps = 5;
  EXPECT_EQ(MpcSettingsJson(o, false)["plan_steps"], 5);
  EXPECT_FALSE(MpcSettingsJson(o, true).contains("plan_steps"));  // the linear MPC ignores it
  const auto mpc = MakeSamplingMpcPolicy(*f.env, f.spec, weak, o);
  EXPECT_NE(mpc->Describe().find("over the first 5"), std::string::npos) << mpc->Describe();
  BatchOptions b;
  b.episodes = 3;
  b.seed = 5;
  b.rollout.steps = 200;
  b.threads = 1;
  b.init_state = std::vector<double>{0.4, 0.4};  // the weak victim loses it
  for (const EpisodeResult& r : RunEpisodes(*f.env, *mpc, f.spec, b)) {
    EXPECT_TRUE(r.safe) << "min robustness " << r.min_robustness;
  }
}

TEST(SamplingMpc, PlansOnACopyOfTheMujocoPlant) {
  const auto f = testing::MakeEnvFixture("hopper", "zero");
  const std::shared_ptr<const Policy> zero = ResolvePolicy("zero", *f.env);
  MpcOptions o;
  o.horizon = 10;
  o.samples = 4;
  o.iterations = 1;
  const auto mpc = MakeSamplingMpcPolicy(*f.env, f.spec, zero, o);
  auto env = f.env->Clone();
  env->Reset(3);
  SimState before, after;
  env->Save(before);
  std::vector<double> obs(static_cast<size_t>(env->Spec().ObsDim())), action(3, 1.0);
  env->Observe(obs);
  ActContext ctx;
  ctx.plant = env.get();
  mpc->Act(obs, action, ctx);
  env->Save(after);
  EXPECT_EQ(before.data, after.data);         // the plant itself is untouched
  for (double a : action) EXPECT_EQ(a, 0.0);  // standing for 10 steps keeps z > 0.8: the base's action
}

TEST(SamplingMpc, WithoutAPlantOrWithBadSettingsIsAnInputError) {
  const auto f = testing::MakeEnvFixture("pendulum", "lqr");
  const std::shared_ptr<const Policy> lqr = ResolvePolicy("lqr", *f.env);
  const auto mpc = MakeSamplingMpcPolicy(*f.env, f.spec, lqr, MpcOptions{});
  std::vector<double> obs(2, 0.0), action(1);
  ActContext ctx;
  EXPECT_THROW(mpc->Act(obs, action, ctx), InputError);
  MpcOptions bad;
  bad.samples = 0;
  EXPECT_THROW(MakeSamplingMpcPolicy(*f.env, f.spec, lqr, bad), InputError);
  const auto other = testing::MakeEnvFixture("car-platoon-4", "lqr");
  auto plant = other.env->Clone();
  ctx.plant = plant.get();
  EXPECT_THROW(mpc->Act(obs, action, ctx), InputError);  // planned for pendulum, asked to fly a platoon
}

TEST(ResolveFallback, MpcIsLinearOnLinearEnvsWithAffineSpecsElseSampling) {
  const auto p = testing::MakeEnvFixture("car-platoon-4", "lqr");
  const std::shared_ptr<const Policy> lqr = ResolvePolicy("lqr", *p.env);
  EXPECT_NE(ResolveFallbackPolicy("mpc", *p.env, p.spec, MpcOptions{}, lqr)->Describe().find("linear program"),
            std::string::npos);
  const auto h = testing::MakeEnvFixture("hopper", "zero");
  const std::shared_ptr<const Policy> zero = ResolvePolicy("zero", *h.env);
  EXPECT_NE(ResolveFallbackPolicy("mpc", *h.env, h.spec, MpcOptions{}, zero)->Describe().find("sampling"),
            std::string::npos);
  EXPECT_TRUE(UsesLinearMpc(*p.env, p.spec));
  EXPECT_FALSE(UsesLinearMpc(*h.env, h.spec));
  EXPECT_EQ(MpcSettingsJson(MpcOptions{}, true).size(), 3u);
  EXPECT_TRUE(MpcSettingsJson(MpcOptions{}, false).contains("samples"));
}

}  // namespace
}  // namespace advshield
