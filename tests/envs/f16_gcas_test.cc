// The f16-gcas env against facts of the original AeroBench v1 model (issue 7 item 4) for
// both simulators, plus the env contract (dims, Save/Restore replay, divergence).
#include "advshield/envs/f16/f16_gcas.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "advshield/core/error.h"
#include "advshield/envs/registry.h"
#include "advshield/policy/policy.h"
#include "advshield/spec/spec.h"

namespace advshield::f16 {
namespace {

struct Flight {
  bool safe = true;           // flight limits held at every visited state
  double min_h = 1e300;       // ft
  double t_min_h = 0.0;       // s
  double t_pull = -1.0;       // first time in PULL
  double t_done = -1.0;       // first time in DONE
  double t_violation = -1.0;  // first violating time
  int steps = 0;
};

Flight Fly(const EnvOptions& options, double vt, int steps) {
  auto env = MakeEnv("f16-gcas", options);
  const auto policy = MakeBuiltinPolicy(*env, "lqr");
  const EnvSpec& es = env->Spec();
  const Spec spec = Spec::Parse(es.default_spec, es.variables);
  auto x0 = NominalInitialState();
  x0[kVt] = vt;
  env->SetState(x0);
  auto& f16 = dynamic_cast<F16GcasEnv&>(*env);
  std::vector<double> obs(8), act(3), vars(es.NumVars());
  ActContext ctx;
  Flight f;
  for (int k = 0; k < steps; ++k) {
    env->Observe(obs);
    policy->Act(obs, act, ctx);
    const StepResult r = env->Step(act);
    EXPECT_FALSE(r.diverged) << "t = " << f16.Time();
    if (r.diverged) break;
    ++f.steps;
    env->Variables(vars);
    if (vars[kH] < f.min_h) f.min_h = vars[kH], f.t_min_h = f16.Time();
    if (f.t_pull < 0 && f16.Mode() == GcasMode::kPull) f.t_pull = f16.Time();
    if (f.t_done < 0 && f16.Mode() == GcasMode::kDone) f.t_done = f16.Time();
    if (!spec.Holds(vars) && f.safe) f.safe = false, f.t_violation = f16.Time();
  }
  return f;
}

// Tolerances: mode switch times are sample times (0.01 s grid) and the facts are quoted to
// 0.1 s ("near 3.3 s", "near 8 s"), so +-0.15 s / +-0.5 s. The minimum altitude is quoted as
// "about 181 / 164 ft"; our Euler reproduces the same discrete map, so +-2 ft; the RK45 result
// depends on the error-control details of the solver (Boost.Odeint with a scipy-like norm, not
// scipy itself), so +-4 ft, which still separates it clearly from the Euler value.
TEST(F16Gcas, EulerFromNominalMatchesTheOriginal) {
  const Flight f = Fly({{"sim", "euler"}}, 540.0, 2000);
  EXPECT_EQ(f.steps, 2000);
  EXPECT_TRUE(f.safe) << "violation at t = " << f.t_violation;
  EXPECT_NEAR(f.t_pull, 3.3, 0.15);
  EXPECT_NEAR(f.t_done, 8.0, 0.5);
  EXPECT_NEAR(f.min_h, 181.0, 2.0);
  EXPECT_NEAR(f.t_min_h, 8.0, 0.5);
  std::printf("euler: pull %.2f done %.2f min_h %.3f at %.2f\n", f.t_pull, f.t_done, f.min_h, f.t_min_h);
  // The authors' gym env rounds the state to float32 after every step: it barely matters.
  const Flight g = Fly({{"sim", "euler"}, {"float32", "on"}}, 540.0, 2000);
  EXPECT_TRUE(g.safe);
  EXPECT_NEAR(g.t_pull, f.t_pull, 0.015);
  EXPECT_NEAR(g.min_h, f.min_h, 0.5);
  std::printf("euler float32: pull %.2f done %.2f min_h %.3f\n", g.t_pull, g.t_done, g.min_h);
}

TEST(F16Gcas, Rk45FromNominalMatchesTheOriginal) {
  // The benchmark's own simulator: LQR inside the ODE, dense output, 15 s.
  const Flight f = Fly({{"sim", "rk45"}, {"llc", "lqr"}}, 540.0, 1500);
  EXPECT_EQ(f.steps, 1500);
  EXPECT_TRUE(f.safe) << "violation at t = " << f.t_violation;
  EXPECT_NEAR(f.t_pull, 3.3, 0.15);
  EXPECT_NEAR(f.t_done, 8.0, 0.5);
  EXPECT_NEAR(f.min_h, 164.0, 4.0);
  EXPECT_NEAR(f.t_min_h, 8.0, 0.5);
  std::printf("rk45 dense: pull %.2f done %.2f min_h %.3f at %.2f\n", f.t_pull, f.t_done, f.min_h, f.t_min_h);
  // With the LQR as an outside policy held over each sample, the loop is a 100 Hz sampled
  // (zero-order-hold) controller instead of a continuous one: the same manoeuvre, the
  // bottom of the dive ~6 ft higher (measured 170.5 ft), so +-10 ft.
  const Flight g = Fly({{"sim", "rk45"}}, 540.0, 1500);
  EXPECT_TRUE(g.safe);
  EXPECT_NEAR(g.t_pull, f.t_pull, 0.05);
  EXPECT_NEAR(g.t_done, f.t_done, 0.1);
  EXPECT_NEAR(g.min_h, f.min_h, 10.0);
  std::printf("rk45 hold: pull %.2f done %.2f min_h %.3f at %.2f\n", g.t_pull, g.t_done, g.min_h, g.t_min_h);
}

TEST(F16Gcas, HigherAirspeedFailsOnAltitude) {
  // Faster dives lose more height before the pull-up: with RK45 the boundary is near 560 ft/s
  // (measured: safe at 560, unsafe at 562), so safe at 555 and unsafe at 565 ft/s.
  const EnvOptions rk = {{"sim", "rk45"}, {"llc", "lqr"}};
  const Flight slow = Fly(rk, 555.0, 1500);
  const Flight fast = Fly(rk, 565.0, 1500);
  std::printf("rk45 555: safe %d min_h %.2f; 565: safe %d min_h %.2f viol %.2f\n", slow.safe, slow.min_h, fast.safe,
              fast.min_h, fast.t_violation);
  EXPECT_TRUE(slow.safe);
  EXPECT_FALSE(fast.safe);
  EXPECT_LT(fast.min_h, 0.0);
  const Flight euler = Fly({{"sim", "euler"}}, 600.0, 2000);
  EXPECT_FALSE(euler.safe);
  EXPECT_LT(euler.min_h, 0.0);
}

TEST(F16Gcas, SurviveRewardIsOnePerStepInsideTheLimitsAndMinusTenAtTheCrash) {
  // The 600 ft/s Euler dive above crashes: 1 per step until then, -10 on the violating step.
  auto env = MakeEnv("f16-gcas", {{"reward", "survive"}});
  const auto policy = MakeBuiltinPolicy(*env, "lqr");
  auto x0 = NominalInitialState();
  x0[kVt] = 600.0;
  env->SetState(x0);
  std::vector<double> obs(8), act(3);
  ActContext ctx;
  int ones = 0;
  StepResult r;
  for (int k = 0; k < 2000; ++k) {
    env->Observe(obs);
    policy->Act(obs, act, ctx);
    r = env->Step(act);
    if (r.terminated) break;
    EXPECT_EQ(r.reward, 1.0) << k;
    ++ones;
  }
  EXPECT_TRUE(r.terminated);
  EXPECT_EQ(r.reward, -10.0);
  EXPECT_GT(ones, 300);
  EXPECT_LT(ones, 1500);
}

TEST(F16Gcas, ContractDimsNamesAndBuiltinPolicy) {
  auto env = MakeEnv("f16-gcas");
  const EnvSpec& s = env->Spec();
  EXPECT_EQ(s.ObsDim(), 8);
  EXPECT_EQ(s.StateDim(), 16);
  EXPECT_EQ(s.ActionDim(), 3);
  EXPECT_EQ(s.horizon, 2000);
  EXPECT_DOUBLE_EQ(s.dt, 0.01);
  EXPECT_EQ(s.state_names[13], "int_nz");
  EXPECT_EQ(s.default_filter, (Names{"vt", "alpha", "phi", "theta", "psi", "h", "pow"}));
  for (const auto& name : {"nz", "ny", "mode", "time", "ps_rate"}) EXPECT_GE(IndexOf(s.variables, name), 0) << name;
  EXPECT_NO_THROW(Spec::Parse(s.SpecText("table-a2"), s.variables));
  EXPECT_NE(MakeBuiltinPolicy(*env, "lqr"), nullptr);
  EXPECT_THROW(MakeEnv("f16-gcas", {{"sim", "rk4"}}), InputError);
  EXPECT_THROW(MakeEnv("f16-gcas", {{"sim", "rk45"}, {"float32", "on"}}), InputError);
  // Resets stay in the Table A.2 box; the nominal set is a point.
  for (uint64_t seed = 0; seed < 20; ++seed) {
    env->Reset(seed);
    std::vector<double> x(16);
    env->GetState(x);
    EXPECT_TRUE(s.initial_set.Contains(x));
    EXPECT_GE(x[kVt], 491.0);
    EXPECT_LE(x[kVt], 545.0);
  }
  // The +-2% box of the falsification script (spec §1.8).
  const Box box2 = MakeEnv("f16-gcas", {{"init", "box2"}})->Spec().initial_set;
  EXPECT_NEAR(box2.low[kVt], 529.2, 1e-9);
  EXPECT_NEAR(box2.high[kVt], 550.8, 1e-9);
  EXPECT_NEAR(box2.low[kTheta], -1.2817698, 1e-7);
  EXPECT_NEAR(box2.high[kPow], 9.18, 1e-12);
  EXPECT_DOUBLE_EQ(box2.low[kBeta], 0.0);
  EXPECT_DOUBLE_EQ(box2.high[kBeta], 0.0);
  auto nominal = MakeEnv("f16-gcas", {{"init", "nominal"}});
  nominal->Reset(3);
  std::vector<double> x(16);
  nominal->GetState(x);
  EXPECT_DOUBLE_EQ(x[kVt], 540.0);
  EXPECT_DOUBLE_EQ(x[kTheta], -0.4 * M_PI);
}

// Save at step 150 (after START->ROLL), run on, restore, run again: bit-identical states.
void CheckReplay(const EnvOptions& options) {
  auto env = MakeEnv("f16-gcas", options);
  const auto policy = MakeBuiltinPolicy(*env, "lqr");
  env->Reset(11);
  std::vector<double> obs(8), act(3), a(16), b(16), va(env->Spec().NumVars()), vb(va.size());
  ActContext ctx;
  auto run = [&](int n) {
    for (int k = 0; k < n; ++k) {
      env->Observe(obs);
      policy->Act(obs, act, ctx);
      env->Step(act);
    }
  };
  run(250);
  SimState snap;
  env->Save(snap);
  run(300);
  env->GetState(a);
  env->Variables(va);
  env->Restore(snap);
  auto clone = env->Clone();
  run(300);
  env->GetState(b);
  env->Variables(vb);
  for (int i = 0; i < 16; ++i) EXPECT_EQ(a[i], b[i]) << i;
  for (size_t i = 0; i < va.size(); ++i) EXPECT_EQ(va[i], vb[i]) << env->Spec().variables[i];
  // A clone continues identically too.
  std::swap(env, clone);
  run(300);
  env->GetState(b);
  for (int i = 0; i < 16; ++i) EXPECT_EQ(a[i], b[i]) << i;
}

TEST(F16Gcas, SaveRestoreReplaysBitExactly) {
  CheckReplay({{"sim", "euler"}});
  CheckReplay({{"sim", "euler"}, {"float32", "on"}});
  CheckReplay({{"sim", "rk45"}});
  CheckReplay({{"sim", "rk45"}, {"llc", "lqr"}});
}

TEST(F16Gcas, DivergenceIsFlagged) {
  for (const char* sim : {"euler", "rk45"}) {
    auto env = MakeEnv("f16-gcas", {{"sim", sim}});
    std::vector<double> x(16);
    env->GetState(x);
    x[kVt] = std::numeric_limits<double>::quiet_NaN();
    env->SetState(x);
    EXPECT_FALSE(env->Healthy());
    const std::vector<double> act(3, 0.0);
    EXPECT_TRUE(env->Step(act).diverged) << sim;
    // A finite but absurd state (zero airspeed) breaks the model down within a few steps.
    env->SetState(NominalInitialState());
    EXPECT_TRUE(env->Healthy());
    std::vector<int> dims{kVt};
    std::vector<double> delta{-540.0};
    env->Perturb(dims, delta);
    bool diverged = false;
    for (int k = 0; k < 10 && !diverged; ++k) diverged = env->Step(act).diverged;
    EXPECT_TRUE(diverged) << sim;
    EXPECT_FALSE(env->Healthy()) << sim;
  }
}

TEST(F16Gcas, ActionReplacesTheLqrUnlessLlcIsLqr) {
  // llc=policy: zero deflection (trim surfaces only) flies differently from the LQR;
  // llc=lqr: the action is ignored and the result equals the LQR policy's.
  auto run = [](const EnvOptions& options, bool zero) {
    auto env = MakeEnv("f16-gcas", options);
    const auto lqr = MakeBuiltinPolicy(*env, "lqr");
    env->SetState(NominalInitialState());
    std::vector<double> obs(8), act(3, 0.0), x(16);
    ActContext ctx;
    for (int k = 0; k < 300; ++k) {
      env->Observe(obs);
      if (zero) {
        std::fill(act.begin(), act.end(), 0.0);
      } else {
        lqr->Act(obs, act, ctx);
      }
      env->Step(act);
    }
    env->GetState(x);
    return x;
  };
  const auto with_lqr = run({}, false);
  const auto with_zero = run({}, true);
  EXPECT_GT(std::abs(with_lqr[kPhi] - with_zero[kPhi]), 0.1);
  const auto inside = run({{"llc", "lqr"}}, true);
  // (equal up to rounding: the policy and the env sum K x in different orders)
  for (int i = 0; i < 16; ++i) EXPECT_NEAR(inside[i], with_lqr[i], 1e-9 * std::max(1.0, std::abs(with_lqr[i]))) << i;
  // Variables: ps_rate is 0 at the start of an episode, then a finite difference in deg/s^2.
  auto env = MakeEnv("f16-gcas");
  env->SetState(NominalInitialState());
  const EnvSpec& s = env->Spec();
  std::vector<double> vars(s.NumVars());
  env->Variables(vars);
  EXPECT_EQ(vars[IndexOf(s.variables, "ps_rate")], 0.0);
  EXPECT_EQ(vars[IndexOf(s.variables, "mode")], 0.0);
  EXPECT_NEAR(vars[IndexOf(s.variables, "alpha_deg")], 2.1215, 1e-12);
  const double ps0 = vars[IndexOf(s.variables, "ps")];
  const std::vector<double> act(3, 0.0);
  for (int k = 0; k < 201; ++k) env->Step(act);
  env->Variables(vars);
  EXPECT_EQ(vars[IndexOf(s.variables, "mode")], 1.0);  // ROLL after t >= 2 s
  EXPECT_NEAR(vars[IndexOf(s.variables, "time")], 2.01, 1e-9);
  EXPECT_NE(vars[IndexOf(s.variables, "ps")], ps0);
  EXPECT_TRUE(std::isfinite(vars[IndexOf(s.variables, "ps_rate")]));
}

TEST(F16Gcas, StevensOptionFliesTheManoeuvreSequence) {
  // No reference numbers exist for the Stevens tables in this scenario; check that the same
  // mode sequence happens (it rolls out later and bottoms out lower than with Morelli).
  const Flight f = Fly({{"aero", "stevens"}}, 540.0, 2000);
  EXPECT_EQ(f.steps, 2000);
  EXPECT_GT(f.t_pull, 3.3);
  EXPECT_LT(f.t_pull, 5.0);
  EXPECT_GT(f.t_done, f.t_pull);
  EXPECT_LT(f.min_h, 181.0);
  std::printf("stevens euler: safe %d pull %.2f done %.2f min_h %.3f\n", f.safe, f.t_pull, f.t_done, f.min_h);
}

}  // namespace
}  // namespace advshield::f16
