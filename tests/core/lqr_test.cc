#include "advshield/core/lqr.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <cmath>

#include "advshield/core/error.h"
#include "advshield/envs/registry.h"
#include "advshield/rollout/rollout.h"

namespace advshield {
namespace {

TEST(Lqr, ScalarCaseMatchesClosedForm) {
  // x+ = a x + b u, cost q x^2 + r u^2: P solves b^2 P^2 - (a^2 - 1) r P - (b^2 q) P ... i.e.
  // b^2 P^2 + (r - a^2 r - b^2 q) P - q r = 0 (positive root); K = a b P / (r + b^2 P).
  const double a = 1.2, b = 0.5, q = 2.0, r = 0.3;
  const double B2 = b * b, c1 = r - a * a * r - B2 * q;
  const double P = (-c1 + std::sqrt(c1 * c1 + 4.0 * B2 * q * r)) / (2.0 * B2);
  const LqrSolution s =
      SolveDiscreteLqr(Mat::Constant(1, 1, a), Mat::Constant(1, 1, b), Mat::Constant(1, 1, q), Mat::Constant(1, 1, r));
  EXPECT_NEAR(s.P(0, 0), P, 1e-12 * P);
  EXPECT_NEAR(s.K(0, 0), a * b * P / (r + B2 * P), 1e-12);
}

TEST(Lqr, DoubleIntegratorSatisfiesRiccatiAndStabilises) {
  Mat A{{1.0, 0.1}, {0.0, 1.0}};
  Mat B{{0.005}, {0.1}};
  const LqrSolution s = SolveDiscreteLqr(A, B, Mat::Identity(2, 2), Mat::Constant(1, 1, 0.1));
  const Mat res = Mat::Identity(2, 2) + A.transpose() * s.P * A -
                  A.transpose() * s.P * B * (0.1 * Mat::Identity(1, 1) + B.transpose() * s.P * B).inverse() *
                      B.transpose() * s.P * A -
                  s.P;
  EXPECT_LT(res.cwiseAbs().maxCoeff(), 1e-10);
  const Eigen::VectorXcd ev = (A - B * s.K).eigenvalues();
  for (int i = 0; i < ev.size(); ++i) EXPECT_LT(std::abs(ev[i]), 1.0);
}

TEST(Lqr, UncontrollableUnstableSystemIsRejected) {
  Mat A{{2.0, 0.0}, {0.0, 0.5}};
  Mat B{{0.0}, {1.0}};
  EXPECT_THROW(SolveDiscreteLqr(A, B, Mat::Identity(2, 2), Mat::Identity(1, 1)), InputError);
}

TEST(Lqr, KeepsPendulumSafeFromThousandInitialStates) {
  const auto env = MakeEnv("pendulum");
  const auto policy = ResolvePolicy("lqr", *env);
  const Spec spec = Spec::Parse(env->Spec().default_spec, env->Spec().variables);
  BatchOptions opts;
  opts.episodes = 1000;
  opts.seed = 2024;
  opts.threads = 2;
  const auto results = RunEpisodes(*env, *policy, spec, opts);
  int safe = 0;
  for (const auto& r : results) safe += r.safe ? 1 : 0;
  EXPECT_EQ(safe, 1000);
}

TEST(Lqr, EveryClassicEnvHasAStabilisingGain) {
  for (const std::string name : {"car-platoon-4", "car-platoon-8", "helicopter"}) {
    const auto env = MakeEnv(name);
    const auto policy = ResolvePolicy("lqr", *env);
    const Spec spec = Spec::Parse(env->Spec().default_spec, env->Spec().variables);
    BatchOptions opts;
    opts.episodes = 50;
    opts.seed = 9;
    const auto results = RunEpisodes(*env, *policy, spec, opts);
    for (const auto& r : results) EXPECT_TRUE(r.safe) << name;
  }
}

}  // namespace
}  // namespace advshield
