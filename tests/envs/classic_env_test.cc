#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <unsupported/Eigen/MatrixFunctions>

#include "advshield/core/error.h"
#include "advshield/envs/classic/linear_env.h"
#include "advshield/envs/registry.h"
#include "advshield/rollout/rollout.h"

namespace advshield {
namespace {

struct Dims {
  const char* name;
  int obs, state, action, horizon;
};

TEST(ClassicEnvs, DimensionsAndHorizonsMatchThePaper) {
  for (const Dims d : {Dims{"pendulum", 2, 2, 1, 200}, Dims{"car-platoon-4", 7, 7, 4, 1000},
                       Dims{"car-platoon-8", 15, 15, 8, 2000}, Dims{"helicopter", 28, 28, 4, 2000}}) {
    const auto env = MakeEnv(d.name);
    const EnvSpec& s = env->Spec();
    EXPECT_EQ(s.ObsDim(), d.obs) << d.name;
    EXPECT_EQ(s.StateDim(), d.state) << d.name;
    EXPECT_EQ(s.ActionDim(), d.action) << d.name;
    EXPECT_EQ(s.horizon, d.horizon) << d.name;
    // The default spec parses and holds at the origin.
    const Spec spec = Spec::Parse(s.default_spec, s.variables);
    std::vector<double> vars(s.NumVars(), 0.0);
    EXPECT_GT(spec.Robustness(vars), 0.0) << d.name;
  }
  EXPECT_TRUE(MakeEnv("helicopter")->Spec().reconstructed);
  EXPECT_FALSE(MakeEnv("pendulum")->Spec().reconstructed);
}

// Closed-form powers of the one-step matrix M (zero action): x_k = M^k x_0.
Vec ClosedForm(const std::string& name, const Mat& M, const Vec& x0, int k) {
  const Eigen::Index n = M.rows();
  if (name == "car-platoon-4" || name == "car-platoon-8") {
    // M = I + N with N nilpotent of index 2, so M^k = I + k N exactly.
    const Mat N = M - Mat::Identity(n, n);
    EXPECT_LT((N * N).cwiseAbs().maxCoeff(), 1e-300);
    return x0 + static_cast<double>(k) * (N * x0);
  }
  if (name == "pendulum") {
    // M = [[1, h], [g h, 1]]: eigenvalues 1 +- h sqrt(g), eigenvectors [1, +-sqrt(g)].
    const double h = 0.01, s = std::sqrt(10.0);
    const double lp = std::pow(1.0 + h * s, k), lm = std::pow(1.0 - h * s, k);
    const double a = 0.5 * (x0[0] + x0[1] / s), b = 0.5 * (x0[0] - x0[1] / s);
    Vec x(2);
    x << a * lp + b * lm, s * (a * lp - b * lm);
    return x;
  }
  // Helicopter: matrix power by Schur-Pade (independent of the step-by-step product).
  return Eigen::MatrixPower<Mat>(M)(static_cast<double>(k)) * x0;
}

TEST(ClassicEnvs, ZeroActionRolloutMatchesClosedForm) {
  for (const std::string name : {"pendulum", "car-platoon-4", "car-platoon-8", "helicopter"}) {
    auto env = MakeEnv(name);
    auto* lin = dynamic_cast<LinearEnv*>(env.get());
    ASSERT_NE(lin, nullptr);
    Mat Ad, Bd;
    lin->DiscreteModel(Ad, Bd);
    env->Reset(42);
    Vec x0(env->Spec().StateDim());
    env->GetState(std::span<double>(x0.data(), x0.size()));
    const auto policy = ResolvePolicy("zero", *env);
    const Spec spec = Spec::Parse(env->Spec().default_spec, env->Spec().variables);
    RolloutOptions opts;
    opts.record = true;
    ActContext ctx;
    RolloutWorkspace work(env->Spec());
    const EpisodeResult r = RunEpisode(*env, *policy, spec, opts, ctx, work);
    ASSERT_EQ(r.steps, env->Spec().horizon);
    for (int k : {1, 17, r.steps / 2, r.steps}) {
      const Vec expect = ClosedForm(name, Ad, x0, k);
      const Vec got = r.trajectory->states.row(k).transpose();
      const double err = (got - expect).cwiseAbs().maxCoeff() / std::max(1.0, expect.cwiseAbs().maxCoeff());
      EXPECT_LT(err, 1e-12) << name << " step " << k;
    }
  }
}

TEST(ClassicEnvs, StepFollowsVrlRewardAndClippingRules) {
  auto env = MakeEnv("car-platoon-4");
  std::vector<double> x(7, 0.0);
  env->SetState(x);
  // One component out of bounds: VRL leaves the action unclipped.
  std::vector<double> u{20.0, 0.0, 0.0, 0.0};
  StepResult r = env->Step(u);
  env->GetState(x);
  EXPECT_DOUBLE_EQ(x[0], 2.0);  // 0.1 * 20, unclipped
  EXPECT_DOUBLE_EQ(x[2], 2.0);
  EXPECT_TRUE(r.terminated);  // x2 = 2 > 0.35 leaves the safe set
  EXPECT_DOUBLE_EQ(r.reward, -900.0);
  // All components above: clipped to the bound.
  env->SetState(std::vector<double>(7, 0.0));
  r = env->Step(std::vector<double>{20.0, 20.0, 20.0, 20.0});
  env->GetState(x);
  EXPECT_DOUBLE_EQ(x[0], 1.0);
  EXPECT_NEAR(x[2], 0.0, 1e-15);  // 0.1 * 10 - 0.1 * 10 up to FMA rounding
  EXPECT_FALSE(r.terminated);
  // Reward from the new state and the unclipped action: -(|x0| + 0.0005 * 4 * 20).
  EXPECT_NEAR(r.reward, -(1.0 + 0.0005 * 80.0), 1e-15);
  // Component-wise clipping on request.
  auto each = MakeEnv("car-platoon-4", {{"clip", "each"}});
  each->SetState(std::vector<double>(7, 0.0));
  each->Step(u);
  each->GetState(x);
  EXPECT_DOUBLE_EQ(x[0], 1.0);
}

TEST(ClassicEnvs, VariantsAndOptions) {
  EXPECT_DOUBLE_EQ(MakeEnv("pendulum")->Spec().initial_set.high[0], 0.3);
  EXPECT_DOUBLE_EQ(MakeEnv("pendulum", {{"variant", "vrl"}})->Spec().initial_set.high[0], 0.35);
  const auto vrl8 = MakeEnv("car-platoon-8", {{"variant", "vrl"}});
  EXPECT_NE(vrl8->Spec().default_spec.find("x1 > -0.9"), std::string::npos);
  EXPECT_NE(MakeEnv("car-platoon-8")->Spec().default_spec.find("x1 > -0.5"), std::string::npos);
  EXPECT_THROW(MakeEnv("pendulum", {{"variant", "nope"}}), InputError);
  EXPECT_THROW(MakeEnv("pendulum", {{"colour", "red"}}), InputError);
  EXPECT_THROW(MakeEnv("cartpole"), InputError);
}

TEST(ClassicEnvs, PendulumVariablesIncludeAliases) {
  auto env = MakeEnv("pendulum");
  EXPECT_EQ(env->Spec().variables, (Names{"x0", "x1", "theta", "theta_dot"}));
  env->SetState(std::vector<double>{0.1, -0.2});
  std::vector<double> v(4);
  env->Variables(v);
  EXPECT_EQ(v, (std::vector<double>{0.1, -0.2, 0.1, -0.2}));
}

TEST(ClassicEnvs, SaveRestoreReplaysBitExactly) {
  for (const std::string name : {"pendulum", "car-platoon-4", "car-platoon-8", "helicopter"}) {
    auto env = MakeEnv(name);
    env->Reset(3);
    const auto policy = ResolvePolicy("lqr", *env);
    ActContext ctx;
    std::vector<double> obs(env->Spec().ObsDim()), act(env->Spec().ActionDim());
    for (int t = 0; t < 10; ++t) {
      env->Observe(obs);
      policy->Act(obs, act, ctx);
      env->Step(act);
    }
    SimState snap;
    env->Save(snap);
    std::vector<double> a(env->Spec().StateDim()), b(env->Spec().StateDim());
    auto run = [&](Env& e, std::vector<double>& out) {
      for (int t = 0; t < 50; ++t) {
        e.Observe(obs);
        policy->Act(obs, act, ctx);
        e.Step(act);
      }
      e.GetState(out);
    };
    auto clone = env->Clone();
    run(*env, a);
    env->Restore(snap);
    run(*env, b);
    EXPECT_EQ(a, b) << name;
    run(*clone, b);
    EXPECT_EQ(a, b) << name;
  }
}

TEST(ClassicEnvs, PerturbMovesOnlyTheNamedDims) {
  auto env = MakeEnv("car-platoon-4");
  env->SetState(std::vector<double>(7, 0.0));
  const auto dims = ResolveAttackDims(env->Spec(), {"x2", "x5"});
  env->Perturb(dims, std::vector<double>{0.01, -0.02});
  std::vector<double> x(7);
  env->GetState(x);
  EXPECT_EQ(x, (std::vector<double>{0, 0, 0.01, 0, 0, -0.02, 0}));
  EXPECT_THROW(ResolveAttackDims(env->Spec(), {"x9"}), InputError);
  EXPECT_THROW(ResolveAttackDims(env->Spec(), {"x1", "x1"}), InputError);
  EXPECT_THROW(ResolveAttackDims(env->Spec(), {}), InputError);
}

TEST(ClassicEnvs, HelicopterInputMatrixIsOrthonormalOnPlantRows) {
  auto env = MakeEnv("helicopter");
  const auto* lin = dynamic_cast<const LinearEnv*>(env.get());
  const Mat& B = lin->System().B;
  EXPECT_LT((B.transpose() * B - Mat::Identity(4, 4)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT(B.bottomRows(20).cwiseAbs().maxCoeff(), 1e-300);
  // Its columns span the coupling block's column space: projecting the block changes nothing.
  const Mat block = lin->System().A.block(0, 8, 8, 20);
  const Mat Bp = B.topRows(8);
  EXPECT_LT((block - Bp * (Bp.transpose() * block)).cwiseAbs().maxCoeff(), 1e-9);
}

}  // namespace
}  // namespace advshield
