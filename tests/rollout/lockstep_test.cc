// Lockstep rollouts: a policy that batches across episodes is called once per step for a
// block of episodes, and every result equals the episode-by-episode path.
#include <gtest/gtest.h>

#include <algorithm>

#include "../counting_batch_policy.h"
#include "../env_fixture.h"
#include "advshield/attack/attack.h"
#include "advshield/core/error.h"
#include "advshield/envs/registry.h"
#include "advshield/rollout/rollout.h"

namespace advshield {
namespace {

using testing::CountingBatchPolicy;

TEST(Lockstep, RolloutsEqualTheEpisodeByEpisodePathAtAnyThreadCount) {
  const auto f = testing::MakeEnvFixture("car-platoon-4", "lqr");
  for (const bool stop : {false, true}) {
    BatchOptions o;
    o.episodes = 150;  // two full blocks and a partial one
    o.seed = 3;
    o.rollout.record = true;
    o.rollout.stop_at_violation = stop;
    const CountingBatchPolicy plain(*f.policy, false);
    const auto want = RunEpisodes(*f.env, plain, f.spec, o);
    EXPECT_EQ(plain.batch_calls, 0);
    for (const int threads : {1, 2}) {
      o.threads = threads;
      const CountingBatchPolicy batched(*f.policy, true);
      const auto got = RunEpisodes(*f.env, batched, f.spec, o);
      EXPECT_EQ(batched.single_calls, 0);
      EXPECT_EQ(batched.widest, std::min<int64_t>(150, kLockstepBlock * threads));
      const int64_t blocks = (150 + kLockstepBlock * threads - 1) / (kLockstepBlock * threads);
      EXPECT_LE(batched.batch_calls, blocks * f.env->Spec().horizon);  // once per step and block
      EXPECT_FALSE(batched.called_off_thread);                         // always from the calling thread
      ASSERT_EQ(got.size(), want.size());
      for (size_t i = 0; i < got.size(); ++i) {
        EXPECT_EQ(got[i].ret, want[i].ret) << i;
        EXPECT_EQ(got[i].min_robustness, want[i].min_robustness) << i;
        EXPECT_EQ(got[i].steps, want[i].steps) << i;
        EXPECT_EQ(got[i].first_violation, want[i].first_violation) << i;
        EXPECT_EQ(got[i].final_state, want[i].final_state) << i;
        EXPECT_TRUE(got[i].trajectory->states == want[i].trajectory->states) << i;
        EXPECT_TRUE(got[i].trajectory->actions == want[i].trajectory->actions) << i;
      }
    }
  }
}

/// Every evaluation, perturbed start and recorded unsafe rollout of `got` equals `want`'s.
void ExpectSameAttackSet(const AttackSet& got, const AttackSet& want) {
  ASSERT_EQ(got.evals.size(), want.evals.size());
  for (size_t i = 0; i < got.evals.size(); ++i) {
    EXPECT_EQ(got.evals[i].k, want.evals[i].k) << i;
    EXPECT_EQ(got.evals[i].delta, want.evals[i].delta) << i;
    EXPECT_EQ(got.evals[i].robustness, want.evals[i].robustness) << i;
    EXPECT_EQ(got.evals[i].start_unsafe, want.evals[i].start_unsafe) << i;
    EXPECT_EQ(got.evals[i].steps, want.evals[i].steps) << i;
    EXPECT_EQ(got.evals[i].ret, want.evals[i].ret) << i;
  }
  EXPECT_EQ(got.perturbed_states, want.perturbed_states);
  EXPECT_EQ(got.perturbed_obs, want.perturbed_obs);
  EXPECT_EQ(got.unsafe_offsets, want.unsafe_offsets);
  EXPECT_EQ(got.unsafe_states, want.unsafe_states);
  EXPECT_EQ(got.unsafe_obs, want.unsafe_obs);
}

TEST(Lockstep, TheRandomAttackGivesTheSameSetInBlocks) {
  const auto f = testing::MakeEnvFixture("car-platoon-4", "lqr");
  const NominalTrajectory nom = MakeNominal(*f.env, *f.policy, f.spec, 3);
  const PerturbationBox box = MakeBox(f.env->Spec(), f.env->Spec().default_filter, 0.4);
  AttackOptions o;
  o.seed = 5;
  o.safe_start_only = true;  // some starts are rejected without a rollout
  const CountingBatchPolicy plain(*f.policy, false);
  const AttackSet want = RandomAttack(*f.env, plain, f.spec, nom, box, 300, o);
  ASSERT_GT(want.UnsafeCount(), 0);
  ASSERT_LT(want.UnsafeCount(), 300);
  for (const int threads : {1, 2}) {
    o.threads = threads;
    const CountingBatchPolicy batched(*f.policy, true);
    const AttackSet got = RandomAttack(*f.env, batched, f.spec, nom, box, 300, o);
    EXPECT_GT(batched.widest, 1);
    EXPECT_FALSE(batched.called_off_thread);
    ExpectSameAttackSet(got, want);
  }
}

/// A small BO attack on car-platoon-4's LQR: every 25th nominal state, 10 calls.
struct SmallBoAttack {
  testing::EnvFixture f = testing::MakeEnvFixture("car-platoon-4", "lqr");
  NominalTrajectory nom = MakeNominal(*f.env, *f.policy, f.spec, 3);
  PerturbationBox box = MakeBox(f.env->Spec(), f.env->Spec().default_filter, 0.4);
  bo::BoOptions bo = [] {
    bo::BoOptions o;
    o.n_calls = 10;
    o.n_initial = 4;
    o.n_candidates = 200;
    return o;
  }();
  static constexpr int kStride = 25;
  AttackSet Run(const Policy& policy, const AttackOptions& o) const {
    return BoAttack(*f.env, policy, f.spec, nom, box, kStride, bo, o);
  }
};

// The BO attack with a batching victim runs the searches of a block of attacked states
// together (one policy call per step for all of them) and gives the one-by-one path's set.
TEST(Lockstep, TheBoAttackSearchesABlockTogetherAndGivesTheSameSet) {
  const SmallBoAttack a;
  AttackOptions o;
  o.seed = 7;
  o.safe_start_only = true;
  const CountingBatchPolicy plain(*a.f.policy, false);
  const AttackSet want = a.Run(plain, o);
  const int searches = (a.nom.Horizon() + SmallBoAttack::kStride - 1) / SmallBoAttack::kStride;
  ASSERT_GT(want.UnsafeCount(), 0);
  for (const int threads : {1, 2}) {
    o.threads = threads;
    const CountingBatchPolicy batched(*a.f.policy, true);
    const AttackSet got = a.Run(batched, o);
    EXPECT_GT(batched.widest, searches / 2) << "the searches' rollouts are stepped together";
    EXPECT_LE(batched.widest, searches);
    EXPECT_FALSE(batched.called_off_thread);
    ExpectSameAttackSet(got, want);
  }
}

// A batching victim that throws stops the BO attack with its error: the waiting searches are
// released, none hangs.
TEST(Lockstep, TheBoAttackStopsWithTheErrorOfAFailingBatchedVictim) {
  const SmallBoAttack a;
  for (const int64_t at : {1, 300}) {  // in the first round, and mid-search
    AttackOptions o;
    o.threads = 2;
    CountingBatchPolicy failing(*a.f.policy, true);
    failing.fail_at_batch = at;
    try {
      a.Run(failing, o);
      ADD_FAILURE() << "no error";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("fails at batch"), std::string::npos) << e.what();
    }
  }
}

}  // namespace
}  // namespace advshield
