// Numerical faults from a controller: a NaN or infinite action is never applied to a simulator.
// The step reports diverged and leaves the env as it was, and every loop counts the rollout as
// diverged and unsafe instead of crashing or simulating a silently replaced action.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "../env_fixture.h"
#include "advshield/attack/attack.h"
#include "advshield/eval/evaluate.h"
#include "advshield/rollout/rollout.h"

namespace advshield {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

/// Acts like `inner` while its first observation is below `limit`, and answers NaN (or +inf)
/// beyond it: a controller that breaks down away from its training data.
class BreaksDownBeyond final : public Policy {
 public:
  BreaksDownBeyond(std::shared_ptr<const Policy> inner, double limit, double bad)
      : inner_(std::move(inner)), limit_(limit), bad_(bad) {}
  int ObsDim() const override { return inner_->ObsDim(); }
  int ActionDim() const override { return inner_->ActionDim(); }
  std::string Describe() const override { return "breaks down beyond " + std::to_string(limit_); }
  void Act(std::span<const double> obs, std::span<double> action, ActContext& ctx) const override {
    inner_->Act(obs, action, ctx);
    if (std::abs(obs[0]) > limit_) action[0] = bad_;
  }

 private:
  std::shared_ptr<const Policy> inner_;
  double limit_, bad_;
};

TEST(NonfiniteAction, IsNotAppliedAndTheStepDivergesOnEveryKindOfEnv) {
  for (const std::string name : {"pendulum", "f16-gcas", "hopper"}) {
    auto f = testing::MakeEnvFixture(name, name == "hopper" ? "zero" : "lqr");
    f.env->Reset(3);
    const int n = f.env->Spec().StateDim(), m = f.env->Spec().ActionDim();
    std::vector<double> before(static_cast<size_t>(n)), after(static_cast<size_t>(n));
    f.env->GetState(before);
    for (const double bad : {kNan, std::numeric_limits<double>::infinity()}) {
      std::vector<double> action(static_cast<size_t>(m), 0.0);
      action.back() = bad;
      const StepResult r = f.env->Step(action);
      EXPECT_TRUE(r.diverged) << name;
      EXPECT_TRUE(r.terminated) << name;
      EXPECT_EQ(r.reward, 0.0) << name;
      f.env->GetState(after);
      EXPECT_EQ(after, before) << name << ": the env moved";
      EXPECT_TRUE(f.env->Healthy()) << name;
    }
    // A finite action still steps.
    const StepResult ok = f.env->Step(std::vector<double>(static_cast<size_t>(m), 0.0));
    EXPECT_FALSE(ok.diverged) << name;
  }
}

TEST(NonfiniteAction, EndsTheRolloutAsDivergedAndUnsafe) {
  const auto f = testing::MakeEnvFixture("pendulum", "lqr");
  const auto lqr = std::shared_ptr<const Policy>(ResolvePolicy("lqr", *f.env));
  const BreaksDownBeyond nan_policy(lqr, 0.05, kNan);
  auto env = f.env->Clone();
  env->SetState(std::vector<double>{0.2, 0.0});  // beyond the limit from the first step
  RolloutWorkspace work(f.env->Spec());
  ActContext ctx;
  const EpisodeResult r = RunEpisode(*env, nan_policy, f.spec, RolloutOptions{}, ctx, work);
  EXPECT_TRUE(r.diverged);
  EXPECT_FALSE(r.safe);
  EXPECT_EQ(r.steps, 1);
  EXPECT_EQ(r.min_robustness, -std::numeric_limits<double>::infinity());
  EXPECT_EQ(r.final_state, (Vec{{0.2, 0.0}}));  // the NaN never reached the state
}

TEST(NonfiniteAction, AttacksAndEvaluationsCountItAsDiverged) {
  const auto f = testing::MakeEnvFixture("pendulum", "lqr");
  const auto lqr = std::shared_ptr<const Policy>(ResolvePolicy("lqr", *f.env));
  const NominalTrajectory nominal = MakeNominal(*f.env, *lqr, f.spec, 1, 10);
  const PerturbationBox box = MakeBoxFromInitialSet(f.env->Spec(), f.env->Spec().default_filter);
  // The LQR's nominal trajectory stays within 0.5 of the origin; perturbed starts beyond 0.3 break
  // the controller down.
  const auto broken = std::make_shared<const BreaksDownBeyond>(lqr, 0.3, kNan);
  AttackOptions o;
  o.seed = 4;
  const AttackSet set = RandomAttack(*f.env, *broken, f.spec, nominal, box, 400, o);
  EXPECT_GT(set.DivergedCount(), 0);
  EXPECT_LT(set.DivergedCount(), 400);
  for (const auto& e : set.evals) {
    if (e.diverged) {
      EXPECT_TRUE(e.unsafe);
    }
  }
  const PerformanceResult p = EvaluatePerformance(*f.env, *broken, f.spec, nominal, box, 200, 9, 2);
  const PerformanceResult q = EvaluatePerformance(*f.env, *lqr, f.spec, nominal, box, 200, 9, 2);
  EXPECT_GT(p.diverged, 0);
  EXPECT_EQ(q.diverged, 0);
  EXPECT_LE(p.safe.count, 200 - p.diverged);
  EXPECT_TRUE(std::isfinite(p.ret.mean));
}

}  // namespace
}  // namespace advshield
