#include "advshield/fallback/mpc_policy.h"

#include <gtest/gtest.h>

#include "advshield/ceiling/ceiling.h"
#include "advshield/core/error.h"
#include "advshield/rollout/rollout.h"
#include "../env_fixture.h"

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
  for (Eigen::Index t = 0; t < r.trajectory->robustness.size(); ++t) unsafe_steps += r.trajectory->robustness[t] > 0 ? 0 : 1;
  EXPECT_LE(unsafe_steps, 3) << "the plan must bring the later steps back inside, not only the smallest slack";
  EXPECT_GT(r.trajectory->robustness.tail(100).minCoeff(), 0.04);  // and then keeps about its margin
}

TEST(LinearMpc, KeepsEveryLpRecoverableStateOfAnAttackSafe) {
  const auto f = testing::MakeEnvFixture("car-platoon-4", "lqr");
  const NominalTrajectory nominal = MakeNominal(*f.env, *f.policy, f.spec, 3);
  AttackOptions o;
  o.seed = 5;
  o.horizon = 100;
  const AttackSet set = RandomAttack(*f.env, *f.policy, f.spec, nominal,
                                     MakeBox(f.env->Spec(), {"x1", "x2", "x4"}, 0.45), 400, o);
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

}  // namespace
}  // namespace advshield
