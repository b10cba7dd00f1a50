#include "advshield/envs/classic/linear_system_file.h"

#include <gtest/gtest.h>

#include <fmt/format.h>

#include <string>

#include "advshield/ceiling/linear_recovery.h"
#include "advshield/core/error.h"
#include "advshield/envs/classic/linear_env.h"
#include "advshield/envs/registry.h"
#include "advshield/policy/policy.h"
#include "advshield/rollout/rollout.h"
#include "advshield/spec/spec.h"
#include "rollout_compare.h"

namespace advshield {
namespace {

std::string Example(const std::string& name) { return std::string(ADVSHIELD_SOURCE_DIR) + "/examples/linear/" + name; }

using testing::ExpectIdentical;
using testing::Rollouts;

TEST(LinearSystemFile, ThePlatoonFileReproducesTheBuiltinBitForBit) {
  const auto builtin = MakeEnv("car-platoon-4");
  const auto file = MakeEnv(Example("car-platoon-4.yaml"));
  EXPECT_EQ(file->Spec().default_spec, builtin->Spec().default_spec);
  EXPECT_EQ(file->Spec().horizon, 1000);
  EXPECT_FALSE(file->Spec().definition_hash.empty());
  EXPECT_TRUE(builtin->Spec().definition_hash.empty());
  // The builtin LQR (solved from the file's matrices), a random controller (VRL's clipping
  // rule matters: its actions leave the bounds) and the zoo's DDPG victim.
  for (const std::string& policy : std::vector<std::string>{
           "lqr", "random", "3*lqr",
           std::string(ADVSHIELD_SOURCE_DIR) + "/zoo/car-platoon-4-ddpg/car-platoon-4-ddpg.policy"}) {
    ExpectIdentical(Rollouts(*file, policy, 6), Rollouts(*builtin, policy, 6), policy);
  }
  // The exact ceiling's problem is the same too.
  const Spec spec = Spec::Parse(builtin->Spec().default_spec, builtin->Spec().variables);
  const auto a = LinearSafetyProblem::FromEnv(dynamic_cast<const LinearEnv&>(*file), spec);
  const auto b = LinearSafetyProblem::FromEnv(dynamic_cast<const LinearEnv&>(*builtin), spec);
  EXPECT_TRUE(a.A == b.A && a.B == b.B && a.c == b.c && a.G == b.G && a.h == b.h);
}

TEST(LinearSystemFile, TheContinuousPendulumFileMatchesTheBuiltinUnderItsOwnNames) {
  const auto file = MakeEnv(Example("pendulum.yaml"));
  EXPECT_EQ(file->Spec().default_spec, "theta > -0.5 && theta < 0.5 && theta_dot > -0.5 && theta_dot < 0.5");
  EXPECT_EQ(file->Spec().action_names, Names{"torque"});
  ExpectIdentical(Rollouts(*file, "lqr", 4), Rollouts(*MakeEnv("pendulum"), "lqr", 4), "pendulum lqr");
}

TEST(LinearSystemFile, AnAffineSystemIsHeldAtItsEquilibriumAndCostsNothingThere) {
  const auto env = MakeEnv(Example("heated-room.yaml"));
  const auto lqr = ResolvePolicy("lqr", *env);
  const std::vector<double> eq = {21.0, 13.0};
  env->SetState(eq);
  std::vector<double> u(1), obs(2);
  ActContext ctx;
  env->Observe(obs);
  lqr->Act(obs, u, ctx);
  EXPECT_NEAR(u[0], 0.64, 1e-12);  // the equilibrium's action
  const StepResult r = env->Step(u);
  env->GetState(obs);
  EXPECT_NEAR(obs[0], 21.0, 1e-12);
  EXPECT_NEAR(obs[1], 13.0, 1e-12);
  EXPECT_NEAR(r.reward, 0.0, 1e-12);
  // From the initial set the LQR converges to it and stays safe.
  for (const auto& e : Rollouts(*env, "lqr", 4)) {
    EXPECT_TRUE(e.safe);
    EXPECT_NEAR(e.final_state[0], 21.0, 1e-3);
  }
}

// x+ = x + u + c on one state, u in [-0.5, 0.5], safe |x| < 10: with c = 1 the state drifts by at
// least 0.5 a step, so from 0 it reaches 10 at step 20 whatever the actions (a window of 40); with c = 0.4 the
// action cancels the drift and holds it.
std::unique_ptr<Env> Drift(double c, const std::string& equilibrium) {
  return ParseLinearSystem(fmt::format("kind: linear\nname: drift\ntime: discrete\ndt: 1\nA: [[1]]\nB: [[1]]\n"
                                       "c: [{}]\naction_bounds: {{low: -0.5, high: 0.5}}\ninitial_set: {{low: 0, "
                                       "high: 0}}\nsafe_set: {{low: -10, high: 10}}\nhorizon: 40\n{}",
                                       c, equilibrium),
                           "drift.yaml");
}

RecoveryPlan DecideFromZero(const Env& env) {
  const Spec spec = Spec::Parse(env.Spec().default_spec, env.Spec().variables);
  const auto p = LinearSafetyProblem::FromEnv(dynamic_cast<const LinearEnv&>(env), spec);
  return DecideLinearRecovery(p, Vec::Zero(1), 40);
}

TEST(LinearSystemFile, TheExactCeilingSeesTheAffineTerm) {
  const auto doomed = Drift(1.0, "");
  const RecoveryPlan lost = DecideFromZero(*doomed);
  EXPECT_FALSE(lost.recoverable);
  // The best plan brakes at -0.5 throughout: x_t = 0.5 t, so the smallest slack over the
  // decisive prefix of the window is 10 - 0.5 * its length.
  EXPECT_NEAR(lost.margin, 10.0 - 0.5 * lost.decided_at, 1e-9);
  EXPECT_GT(lost.decided_at, 20);
  // Without an equilibrium an affine system has no builtin LQR.
  EXPECT_TRUE(doomed->BuiltinPolicies().empty());
  EXPECT_THROW(ResolvePolicy("lqr", *doomed), InputError);

  const auto held = Drift(0.4, "equilibrium: {state: [0], action: -0.4}\n");
  const RecoveryPlan kept = DecideFromZero(*held);
  EXPECT_TRUE(kept.recoverable);
  EXPECT_NEAR(kept.margin, 10.0, 1e-9);
  for (const auto& e : Rollouts(*held, "lqr", 2)) EXPECT_NEAR(e.final_state[0], 0.0, 1e-12);
}

std::string ErrorOf(const std::string& text) {
  try {
    ParseLinearSystem(text, "my-system.yaml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(LinearSystemFile, BadFilesNameTheKeyAndTheFix) {
  const std::string ok =
      "kind: linear\nname: s\ntime: discrete\ndt: 0.1\nA: [[1, 0.1], [0, 1]]\nB: [[0], [0.1]]\n"
      "action_bounds: {low: -1, high: 1}\ninitial_set: {low: -0.1, high: 0.1}\nsafe_set: {low: -1, high: 1}\n"
      "horizon: 100\n";
  EXPECT_EQ(ErrorOf(ok), "");
  const auto replace = [&](const std::string& from, const std::string& to) {
    std::string t = ok;
    t.replace(t.find(from), from.size(), to);
    return ErrorOf(t);
  };
  EXPECT_NE(replace("A: [[1, 0.1], [0, 1]]", "A: [[1, 0.1], [0]]").find("'A' row 2 has 1 entries, row 1 has 2"),
            std::string::npos);
  EXPECT_NE(replace("A: [[1, 0.1], [0, 1]]", "A: [[1, 0.1]]").find("'A' is 1 x 2; it must be square"),
            std::string::npos);
  EXPECT_NE(replace("B: [[0], [0.1]]", "B: [[0]]").find("'B' has 1 rows; it needs 2"), std::string::npos);
  EXPECT_NE(replace("time: discrete", "time: hybrid").find("'time' is 'hybrid'; use discrete"), std::string::npos);
  EXPECT_NE(replace("horizon: 100", "horizon: 100\nhorizn: 3").find("unknown key 'horizn'"), std::string::npos);
  EXPECT_NE(replace("safe_set: {low: -1, high: 1}", "safe_set: {low: [-1, -1, -1], high: 1}")
                .find("'safe_set.low' has 3 numbers; it needs 2"),
            std::string::npos);
  EXPECT_NE(replace("safe_set: {low: -1, high: 1}", "safe_set: {low: 1, high: 1}").find("low must be < high"),
            std::string::npos);
  EXPECT_NE(replace("A: [[1, 0.1], [0, 1]]", "A: [[1, x], [0, 1]]").find("'A row 1' must hold numbers; got 'x'"),
            std::string::npos);
  EXPECT_NE(replace("name: s", "name: s\nstate_names: [p, 2v]").find("name '2v' is not an identifier"),
            std::string::npos);
  EXPECT_NE(replace("name: s", "name: s\nequilibrium: {state: [1, 1]}").find("is not an equilibrium"),
            std::string::npos);
  EXPECT_NE(replace("kind: linear", "kind: mujoco").find("'kind' is 'mujoco'"), std::string::npos);
  EXPECT_NE(ErrorOf("kind: linear\nname: [").find("YAML syntax error"), std::string::npos);
  // Every message names the file.
  EXPECT_EQ(replace("horizon: 100", "horizon: 0").rfind("my-system.yaml: ", 0), 0u);
  // Through MakeEnv: options are refused, a missing file is named.
  EXPECT_THROW(MakeEnv(Example("car-platoon-4.yaml"), {{"clip", "each"}}), InputError);
  try {
    MakeEnv("no/such/system.yaml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no/such/system.yaml"), std::string::npos);
  }
}

}  // namespace
}  // namespace advshield
