#include "advshield/ceiling/offset_search.h"

#include <gtest/gtest.h>

#include "../counting_batch_policy.h"
#include "../env_fixture.h"
#include "advshield/core/error.h"
#include "advshield/rollout/rollout.h"

namespace advshield {
namespace {

// The pendulum from (0.4, 0.4) rad, rad/s: 0.2 x the LQR gain lets |theta| pass 0.5 within
// 60 steps, while offsets to it can hold it (the LQR itself does).
struct WeakPendulum {
  testing::EnvFixture f = testing::MakeEnvFixture("pendulum", "lqr");
  std::unique_ptr<Policy> weak = ResolvePolicy("0.2*lqr", *f.env);
  SimState start;
  WeakPendulum() {
    auto env = f.env->Clone();
    env->SetState(std::vector<double>{0.4, 0.4});
    env->Save(start);
  }
  static SamplingOptions Options() {
    SamplingOptions o;
    o.samples = 16;
    o.iterations = 4;
    o.elites = 4;
    o.knots = 3;
    o.plan_steps = 60;
    return o;
  }
};

TEST(OffsetSearch, WarmStartTriesTheBaseThenTheWarmPlan) {
  WeakPendulum p;
  OffsetSearch search(*p.f.env, p.f.spec, {p.weak.get()}, WeakPendulum::Options());
  const int window = 60;
  {
    auto env = p.f.env->Clone();
    env->Restore(p.start);
    RolloutWorkspace work(env->Spec());
    RolloutOptions ro;
    ro.steps = window;
    ActContext ctx;
    ASSERT_FALSE(RunEpisode(*env, *p.weak, p.f.spec, ro, ctx, work).safe);
  }
  const OffsetSearch::Outcome& cold = search.Run(p.start, window, 1, 2, 0.05, 0.05);
  ASSERT_TRUE(cold.stopped) << "the cold search must find a plan holding 0.05 inside the spec";
  ASSERT_EQ(cold.offsets.size(), 3);  // 3 knots x 1 action
  const Vec plan = cold.offsets;
  const RowMat actions = cold.actions;

  // The base alone fails (it is the weak victim), so the warm plan, tried second, stops the
  // search: two candidates, the first cut short at its violation, the second the full window.
  const OffsetSearch::Outcome& warm = search.Run(p.start, window, 99, 2, 0.05, 0.05, &plan);
  EXPECT_TRUE(warm.stopped);
  EXPECT_EQ(warm.offsets, plan);
  EXPECT_EQ(warm.actions, actions);
  EXPECT_GT(warm.steps, window);
  EXPECT_LT(warm.steps, 2 * window + 1);
}

TEST(OffsetSearch, StepFirstActionGivesTheStateTheFirstActionLeadsTo) {
  WeakPendulum p;
  OffsetSearch search(*p.f.env, p.f.spec, {p.weak.get()}, WeakPendulum::Options());
  const OffsetSearch::Outcome& o = search.Run(p.start, 60, 1, 2, 0.05, 0.05);
  SimState from_search;
  search.StepFirstAction(p.start, from_search);
  auto env = p.f.env->Clone();
  env->Restore(p.start);
  const std::vector<double> a = {o.actions(0, 0)};
  env->Step(a);
  SimState next;
  env->Save(next);
  EXPECT_EQ(next.data, from_search.data);
  EXPECT_NE(next.data, p.start.data);
}

// Mean squared offset in half-ranges (the pendulum's torque half-range is the bound's).
double MeanSquaredOffset(const Vec& offsets, double half) { return (offsets.array() / half).square().mean(); }

TEST(OffsetSearch, AnOffsetPriceFindsASmallerSafeCorrectionThanTheFirstOne) {
  WeakPendulum p;
  const int window = 60;
  const double half = 0.5 * (p.f.env->Spec().action_bounds.high[0] - p.f.env->Spec().action_bounds.low[0]);
  OffsetSearch first(*p.f.env, p.f.spec, {p.weak.get()}, WeakPendulum::Options());
  const OffsetSearch::Outcome a = first.Run(p.start, window, 1, 2, 0.05, 0.05);
  ASSERT_TRUE(a.stopped);
  SamplingOptions priced = WeakPendulum::Options();
  priced.offset_weight = 0.1;
  OffsetSearch smallest(*p.f.env, p.f.spec, {p.weak.get()}, priced);
  const OffsetSearch::Outcome b = smallest.Run(p.start, window, 1, 2, 0.05, 0.05);
  // It searches every iteration (the base fails, so nothing stops it) and keeps a safe plan:
  // the same first candidates as the unpriced search, so at least as small a correction.
  EXPECT_FALSE(b.stopped);
  EXPECT_GT(b.steps, a.steps);
  EXPECT_GT(b.best_score, window + 1 - 0.1) << "a safe plan (window + 1, minus at most the price)";
  EXPECT_LT(MeanSquaredOffset(b.offsets, half), MeanSquaredOffset(a.offsets, half));
  // Where the base itself holds the margin it stops at once with zero offsets.
  auto env = p.f.env->Clone();
  env->SetState(std::vector<double>{0.05, 0.0});
  SimState calm;
  env->Save(calm);
  const OffsetSearch::Outcome& c = smallest.Run(calm, window, 1, 2, 0.05, 0.05);
  EXPECT_TRUE(c.stopped);
  EXPECT_EQ(c.offsets.squaredNorm(), 0.0);
  EXPECT_EQ(c.steps, window);
  priced.offset_weight = 0.2;
  EXPECT_THROW(CheckSamplingOptions(priced, "test"), InputError);
}

void ExpectSameOutcome(const OffsetSearch::Outcome& a, const OffsetSearch::Outcome& b) {
  EXPECT_EQ(a.stopped, b.stopped);
  EXPECT_EQ(a.robustness, b.robustness);
  EXPECT_EQ(a.best_score, b.best_score);
  EXPECT_EQ(a.actions, b.actions);
  EXPECT_EQ(a.offsets, b.offsets);
  EXPECT_EQ(a.steps, b.steps);
}

// A base that batches (a batched Python callable) has each iteration's candidates stepped
// together in groups of 8, one call per step, with the outcome of one candidate at a time.
TEST(OffsetSearch, ABatchingBaseGetsOneCallPerStepForEachGroupOfCandidatesWithTheSameOutcome) {
  WeakPendulum p;
  const int window = 60;
  testing::CountingBatchPolicy batching(*p.weak, true);
  for (const double price : {0.0, 0.1}) {
    SamplingOptions o = WeakPendulum::Options();
    o.offset_weight = price;
    OffsetSearch one(*p.f.env, p.f.spec, {p.weak.get()}, o);
    OffsetSearch together(*p.f.env, p.f.spec, {&batching}, o);
    const OffsetSearch::Outcome a = one.Run(p.start, window, 1, 2, 0.05, 0.05);
    const OffsetSearch::Outcome& b = together.Run(p.start, window, 1, 2, 0.05, 0.05);
    SCOPED_TRACE(price);
    ExpectSameOutcome(a, b);
    const Vec warm = a.offsets;
    const OffsetSearch::Outcome aw = one.Run(p.start, window, 7, 3, 0.05, 0.05, &warm);
    ExpectSameOutcome(aw, together.Run(p.start, window, 7, 3, 0.05, 0.05, &warm));
  }
  EXPECT_EQ(batching.single_calls, 0);
  EXPECT_EQ(batching.widest, 8) << "16 candidates are stepped in two groups of 8";
  // One call per step of the longest candidate of each group: at most window per group, for
  // 4 searches of 4 iterations of 2 groups.
  EXPECT_LE(batching.batch_calls, 4 * WeakPendulum::Options().iterations * 2 * window);
}

// The same on the MuJoCo hopper: every candidate's env clone restores the exact start.
TEST(OffsetSearch, ABatchingBaseOnTheHopperGivesTheSameOutcome) {
  const auto f = testing::MakeEnvFixture("hopper", "zero");
  const std::unique_ptr<Policy> zero = ResolvePolicy("zero", *f.env);
  testing::CountingBatchPolicy batching(*zero, true);
  auto env = f.env->Clone();
  env->Reset(5);
  SimState start;
  env->Save(start);
  SamplingOptions o;
  o.samples = 6;
  o.iterations = 2;
  o.elites = 2;
  o.plan_steps = 30;
  OffsetSearch one(*f.env, f.spec, {zero.get()}, o);
  OffsetSearch together(*f.env, f.spec, {&batching}, o);
  // A stop threshold above any robustness, so that every candidate runs.
  const OffsetSearch::Outcome a = one.Run(start, 80, 3, 4, 1e9);
  ExpectSameOutcome(a, together.Run(start, 80, 3, 4, 1e9));
  EXPECT_LT(a.steps, int64_t{6} * 2 * 80) << "some candidates fall before the window's end, so the batch shrinks";
  EXPECT_EQ(batching.widest, 6);
}

}  // namespace
}  // namespace advshield
