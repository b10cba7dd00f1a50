// MuJoCo envs against the fact sheet docs/mujoco.md (numbers measured on MuJoCo 2.2.2 with
// the Gymnasium models), plus replay, divergence, attack filter and spec variables.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <numeric>

#include "advshield/core/error.h"
#include "advshield/envs/mujoco/data_path.h"
#include "advshield/envs/mujoco/mujoco_env.h"
#include "advshield/envs/registry.h"
#include "advshield/policy/mlp_policy.h"
#include "advshield/rollout/rollout.h"
#include "advshield/spec/spec.h"

namespace advshield {
namespace {

const char* const kRobots[] = {"hopper", "half-cheetah", "ant", "humanoid"};

std::unique_ptr<MujocoEnv> Make(const std::string& name) {
  auto env = MakeEnv(name);
  auto* mj = dynamic_cast<MujocoEnv*>(env.get());
  EXPECT_NE(mj, nullptr);
  env.release();
  return std::unique_ptr<MujocoEnv>(mj);
}

// Sheet values carry 10 significant digits; |value| < 1e-12 entries are floating-point noise.
void ExpectNear10(const std::vector<double>& expect, const double* got, const std::string& what) {
  for (size_t i = 0; i < expect.size(); ++i) {
    EXPECT_NEAR(got[i], expect[i], 1e-9 * std::max(1.0, std::abs(expect[i])) + 1e-12) << what << "[" << i << "]";
  }
}

struct ModelFacts {
  const char* file;
  int nq, nv, nu, nbody, ntendon;
  double mass, torso_z, torso_com_z;
  std::vector<double> qpos100, qvel100;
  int contacts100;
  std::vector<double> qpos1000_head;
};

const std::vector<ModelFacts>& Facts() {
  // clang-format off
  static const std::vector<ModelFacts> facts = {
      {"hopper.xml", 6, 6, 3, 5, 0, 15.8200134059, 1.25, 1.25,
       {-0.001918672168, 1.205528566, -0.004024645557, -0.0008139095017, -0.004730054629, 0.008642060592},
       {-0.005984362509, 0.06267972094, -0.06247594237, -0.01584126257, -0.09205042071, -0.04531737753},
       2,
       {-0.2457448529, 0.1747881982, -2.238235543, -0.4465199507, -2.632982669, 0.7915477278}},
      {"half_cheetah.xml", 9, 9, 6, 8, 0, 14.0, 0.7, 0.725398313027,
       {-0.01383738232, -0.1275868902, 0.05071510485, 0.02089164521, 0.05755089153, -0.02685160871,
        -0.04588717822, -0.1290273478, -0.1210984552},
       {-0.01516881169, -0.008751821727, 0.006634305573, 0.009488625382, 0.01278585987, -0.003950829048,
        -0.05661197824, -0.02123474883, -0.003609312581},
       2,
       {-0.01231863311, -0.1324450827, 0.05212472128, 0.03420371676, 0.06786349146, -0.01390691112}},
      {"ant.xml", 15, 14, 8, 14, 0, 0.910880082707, 0.75, 0.75,
       {0, 0, 0.5540666918, 1, 0, 0, 0, 0, 0.9627763604, 0, -0.9627763604, 0, -0.9627763604, 0, 0.9627763604},
       {0, 0, -0.01059770285, 0, 0, 0, 0, -0.02861272341, 0, 0.02861272341, 0, 0.02861272341, 0, -0.02861272341},
       4,
       {0, 0, 0.4720465275, 1, 0, 0}},
      {"humanoid.xml", 24, 23, 17, 14, 2, 42.1160304921, 1.4, 1.43466259111,
       {0.01551026985, -0.000205257908, 1.278127887, 0.9956441237, -5.565683272e-05, 0.09323500555,
        9.751282794e-05, 0.0001158516497, -0.2655241221, 0.00280514377, -0.002784404714, -8.250228827e-05,
        -0.07830647416, -0.3144154616, 0.003022014414, -0.000212719909, -0.073401458, -0.304457317, 0.4326878285,
        -0.2876003318, -0.277274634, -0.4318280862, 0.2876103386, -0.2774922614},
       {0.1517296322, -0.00361160924, -0.2104563334, -0.000178816092, 1.409067804, 0.007696548667,
        0.003497708901, -1.935544223, 0.03549124352, -0.03960982461, -0.002989316925, -0.7223028493,
        -2.388803061, 0.0398636108, -0.005797396488, -0.6994345662, -2.339656009, 2.050724005, -1.314313107,
        -2.745294824, -2.041694271, 1.310876916, -2.74861058},
       2,
       {-0.516743809, -0.0009918929653, 0.07868612977, 0.7296229146, 0.004146565024, -0.6838193579}},
  };
  // clang-format on
  return facts;
}

TEST(MujocoModels, CompiledModelAndZeroControlTrajectoryMatchTheFactSheet) {
  for (const ModelFacts& f : Facts()) {
    SCOPED_TRACE(f.file);
    const auto model = LoadMjModel(FindDataFile(std::string("mujoco/") + f.file));
    const mjModel* m = model.get();
    EXPECT_EQ(m->nq, f.nq);
    EXPECT_EQ(m->nv, f.nv);
    EXPECT_EQ(m->nu, f.nu);
    EXPECT_EQ(m->na, 0);
    EXPECT_EQ(m->nbody, f.nbody);
    EXPECT_EQ(m->ntendon, f.ntendon);
    EXPECT_NEAR(mj_getTotalmass(m), f.mass, 1e-10 * f.mass);
    mjData* d = mj_makeData(m);
    mj_forward(m, d);
    const int torso = mj_name2id(m, mjOBJ_BODY, "torso");
    ASSERT_EQ(torso, 1);
    EXPECT_NEAR(d->xpos[3 * torso + 2], f.torso_z, 1e-12);
    EXPECT_NEAR(d->xipos[3 * torso + 2], f.torso_com_z, 1e-11);
    EXPECT_EQ(d->ncon, 0);
    for (int i = 0; i < 100; ++i) mj_step(m, d);
    ExpectNear10(f.qpos100, d->qpos, "qpos after 100 steps");
    ExpectNear10(f.qvel100, d->qvel, "qvel after 100 steps");
    EXPECT_EQ(d->ncon, f.contacts100);
    for (int i = 100; i < 1000; ++i) mj_step(m, d);
    ExpectNear10(f.qpos1000_head, d->qpos, "qpos after 1000 steps");
    mj_deleteData(d);
  }
}

// §7 deterministic env rollouts: a_i = hi_i sin(0.3 k + 0.7 i), from qpos0 at rest, no noise.
struct RolloutRow {
  int step;
  double reward, sum_obs, sum_abs_obs;
};
struct RolloutFacts {
  const char* env;
  double reset_sum, reset_abs_sum;
  std::vector<RolloutRow> rows;
  int first_termination;  // 0 = none within 20
  double return_to_termination, plain_sum;
};

TEST(MujocoEnvs, DeterministicRolloutMatchesTheFactSheet) {
  // clang-format off
  const std::vector<RolloutFacts> facts = {
      {"hopper", 1.25, 1.25,
       {{1, 1.025982355, 2.8879192, 3.1074201},
        {5, 1.098248199, 5.9932554, 6.9809208},
        {10, 1.115102203, -0.62455002, 3.7000077},
        {17, -1.225349582, -26.667603, 29.132934},
        {20, -1.458285529, -24.738508, 30.538896}},
       17, 13.11881211, 8.713844297},
      {"half-cheetah", 0.0, 0.0,
       {{1, 0.1719734277, 17.902087, 34.448622},
        {5, -0.6380420992, -14.903701, 24.07113},
        {10, -0.4818143082, -6.992222, 12.177642},
        {20, -0.5095896471, -6.3596718, 16.271715}},
       0, -6.871641233, -6.871641233},
      {"ant", 1.75, 1.75,
       {{1, -0.976901666, 4.0992447, 74.38982},
        {5, -1.464504262, 5.5054828, 27.998584},
        {10, -1.482422718, 5.7049588, 32.85275},
        {20, 0.5131115676, 1.2658667, 28.62322}},
       0, -10.02968936, -10.02968936},
      {"humanoid", 61.56505055, 84.14979415,
       {{1, 4.858474905, 67.686409, 684.22544},
        {5, 4.864427015, 97.346577, 919.57202},
        {10, 4.864422163, -18.792923, 795.75862},
        {16, -3.449522045, 153.43534, 7281.4621},
        {20, 0.1201216649, 214.66209, 1009.6524}},
       16, 68.94496048, 67.62104956},
  };
  // clang-format on
  for (const RolloutFacts& f : facts) {
    SCOPED_TRACE(f.env);
    auto env = Make(f.env);
    const EnvSpec& s = env->Spec();
    const mjModel& m = env->Model();
    std::vector<double> state(s.StateDim(), 0.0);
    std::copy(m.qpos0, m.qpos0 + m.nq, state.begin());
    env->SetState(state);
    std::vector<double> obs(s.ObsDim()), action(s.ActionDim());
    auto sums = [&] {
      env->Observe(obs);
      double a = 0, b = 0;
      for (double o : obs) a += o, b += std::abs(o);
      return std::pair<double, double>(a, b);
    };
    auto rel = [](double v, double digits) { return digits * std::max(1.0, std::abs(v)); };
    auto [s0, a0] = sums();
    EXPECT_NEAR(s0, f.reset_sum, rel(f.reset_sum, 1e-9));
    EXPECT_NEAR(a0, f.reset_abs_sum, rel(f.reset_abs_sum, 1e-9));
    double total = 0, to_term = 0;
    int first_term = 0;
    size_t row = 0;
    for (int k = 1; k <= 20; ++k) {
      for (int i = 0; i < s.ActionDim(); ++i) action[i] = s.action_bounds.high[i] * std::sin(0.3 * k + 0.7 * i);
      const StepResult r = env->Step(action);
      ASSERT_FALSE(r.diverged);
      total += r.reward;
      if (first_term == 0) to_term += r.reward;
      if (r.terminated && first_term == 0) first_term = k;
      if (row < f.rows.size() && f.rows[row].step == k) {
        const RolloutRow& e = f.rows[row++];
        EXPECT_NEAR(r.reward, e.reward, rel(e.reward, 2e-9)) << "step " << k;
        auto [so, sa] = sums();
        EXPECT_NEAR(so, e.sum_obs, rel(e.sum_obs, 1e-6)) << "step " << k;
        EXPECT_NEAR(sa, e.sum_abs_obs, rel(e.sum_abs_obs, 1e-6)) << "step " << k;
      }
    }
    EXPECT_EQ(first_term, f.first_termination);
    EXPECT_NEAR(to_term, f.return_to_termination, rel(f.return_to_termination, 2e-9));
    EXPECT_NEAR(total, f.plain_sum, rel(f.plain_sum, 2e-9));
  }
}

TEST(MujocoEnvs, DimensionsNamesAndDefaultFilters) {
  struct D {
    const char* name;
    int obs, state, action, attack, filter;
    double dt;
  };
  for (const D d : {D{"hopper", 11, 12, 3, 12, 11, 0.008}, D{"half-cheetah", 17, 18, 6, 18, 17, 0.05},
                    D{"ant", 105, 29, 8, 28, 26, 0.05}, D{"humanoid", 348, 47, 17, 46, 44, 0.015}}) {
    SCOPED_TRACE(d.name);
    const auto env = MakeEnv(d.name);
    const EnvSpec& s = env->Spec();
    EXPECT_EQ(s.ObsDim(), d.obs);
    EXPECT_EQ(s.StateDim(), d.state);
    EXPECT_EQ(s.ActionDim(), d.action);
    EXPECT_EQ(s.AttackDim(), d.attack);
    EXPECT_EQ(static_cast<int>(s.default_filter.size()), d.filter);
    EXPECT_EQ(s.horizon, 1000);
    EXPECT_NEAR(s.dt, d.dt, 1e-15);
    EXPECT_EQ(s.initial_set.Dim(), d.state);
    // Every name is unique; the filter resolves by name; the spec variables parse.
    for (const Names* names : {&s.state_names, &s.obs_names, &s.attack_dims, &s.variables}) {
      std::set<std::string> u(names->begin(), names->end());
      EXPECT_EQ(u.size(), names->size());
    }
    EXPECT_EQ(ResolveAttackDims(s, s.default_filter).size(), s.default_filter.size());
    for (const auto& [name, text] : s.specs) EXPECT_NO_THROW(Spec::Parse(text, s.variables)) << name;
  }
  const auto hopper = MakeEnv("hopper");
  const EnvSpec& h = hopper->Spec();
  EXPECT_EQ(h.state_names[1], "qpos:rootz");
  EXPECT_EQ(h.attack_dims[6 + 3], "qvel:thigh_joint");
  EXPECT_EQ(IndexOf(h.default_filter, "qpos:rootx"), -1);
  EXPECT_EQ(ResolveAttackDims(h, {"qpos:rootz", "qvel:thigh_joint"}), (std::vector<int>{1, 9}));
  EXPECT_THROW(ResolveAttackDims(h, {"qpos:nope"}), InputError);
  const auto ant = MakeEnv("ant");
  EXPECT_EQ(IndexOf(ant->Spec().default_filter, "qpos:root_x"), -1);
  EXPECT_EQ(IndexOf(ant->Spec().default_filter, "qpos:root_y"), -1);
  EXPECT_GE(IndexOf(ant->Spec().default_filter, "qpos:root_rx"), 0);
  EXPECT_EQ(h.default_spec, "z > 0.8 && abs(pitch) < 1");
  EXPECT_EQ(ant->Spec().default_spec, "z > 0.26");
  EXPECT_EQ(MakeEnv("humanoid")->Spec().default_spec, "z > 0.78");
}

// Random actions from a fixed stream, shared by the replay checks.
void RandomAction(Rng& rng, const EnvSpec& s, std::vector<double>& a) {
  for (int i = 0; i < s.ActionDim(); ++i) a[i] = rng.Uniform(s.action_bounds.low[i], s.action_bounds.high[i]);
}

struct Trace {
  std::vector<double> values;  // state, obs, variables and reward of every step
};

Trace Replay(Env& env, uint64_t action_seed, int steps) {
  const EnvSpec& s = env.Spec();
  Rng rng(action_seed);
  std::vector<double> a(s.ActionDim()), x(s.StateDim()), o(s.ObsDim()), v(s.NumVars());
  Trace t;
  for (int k = 0; k < steps; ++k) {
    RandomAction(rng, s, a);
    const StepResult r = env.Step(a);
    env.GetState(x);
    env.Observe(o);
    env.Variables(v);
    t.values.insert(t.values.end(), x.begin(), x.end());
    t.values.insert(t.values.end(), o.begin(), o.end());
    t.values.insert(t.values.end(), v.begin(), v.end());
    t.values.push_back(r.reward);
    t.values.push_back(r.terminated ? 1.0 : 0.0);
  }
  return t;
}

bool BitEqual(const Trace& a, const Trace& b) {
  for (size_t i = 0; i < std::min(a.values.size(), b.values.size()); ++i) {
    if (a.values[i] != b.values[i]) {
      std::fprintf(stderr, "first difference at %zu of %zu: %.17g vs %.17g\n", i, a.values.size(), a.values[i],
                   b.values[i]);
      break;
    }
  }
  return a.values.size() == b.values.size() &&
         std::memcmp(a.values.data(), b.values.data(), sizeof(double) * a.values.size()) == 0;
}

TEST(MujocoEnvs, RestoreReplaysBitExactlyOnEveryRobot) {
  for (const char* name : kRobots) {
    SCOPED_TRACE(name);
    const int steps = std::string(name) == "humanoid" ? 15 : 30;
    auto env = MakeEnv(name);
    env->Reset(7);
    Replay(*env, 1, 10);  // move away from the reset state
    SimState saved;
    env->Save(saved);
    const Trace first = Replay(*env, 2, steps);
    // Same env after it has moved on.
    Replay(*env, 3, 5);
    env->Restore(saved);
    EXPECT_TRUE(BitEqual(first, Replay(*env, 2, steps)));
    // A clone taken at another time, and a fresh env of the same spec.
    auto clone = env->Clone();
    clone->Restore(saved);
    EXPECT_TRUE(BitEqual(first, Replay(*clone, 2, steps)));
    auto fresh = MakeEnv(name);
    fresh->Restore(saved);
    EXPECT_TRUE(BitEqual(first, Replay(*fresh, 2, steps)));
    // A zero perturbation changes nothing.
    fresh->Restore(saved);
    const std::vector<int> dims = ResolveAttackDims(fresh->Spec(), fresh->Spec().default_filter);
    const std::vector<double> zeros(dims.size(), 0.0);
    fresh->Perturb(dims, zeros);
    EXPECT_TRUE(BitEqual(first, Replay(*fresh, 2, steps)));
  }
}

TEST(MujocoEnvs, CloneSharesTheModelAndCopiesTheState) {
  auto env = Make("ant");
  env->Reset(3);
  const auto clone = env->Clone();
  const auto* mj = dynamic_cast<const MujocoEnv*>(clone.get());
  ASSERT_NE(mj, nullptr);
  EXPECT_EQ(&mj->Model(), &env->Model());
  EXPECT_NE(&mj->Data(), &env->Data());
  std::vector<double> a(29), b(29);
  env->GetState(a);
  clone->GetState(b);
  EXPECT_EQ(a, b);
  EXPECT_EQ(env->Data().qacc_warmstart[3], mj->Data().qacc_warmstart[3]);
}

TEST(MujocoEnvs, DivergenceIsDetectedAndReported) {
  for (const char* name : kRobots) {
    SCOPED_TRACE(name);
    auto env = MakeEnv(name);
    const EnvSpec& s = env->Spec();
    const int nv =
        s.StateDim() - static_cast<int>(std::count_if(s.state_names.begin(), s.state_names.end(),
                                                      [](const std::string& n) { return n.rfind("qpos:", 0) == 0; }));
    std::vector<double> x(s.StateDim());
    env->Reset(1);
    env->GetState(x);
    // Absurd but finite velocities (below MuJoCo's 1e10 bound): the step must blow up.
    for (int i = s.StateDim() - nv; i < s.StateDim(); ++i) x[i] = 1e9;
    env->SetState(x);
    EXPECT_TRUE(env->Healthy());
    const std::vector<double> zero(s.ActionDim(), 0.0);
    const StepResult r = env->Step(zero);
    EXPECT_TRUE(r.diverged);
    EXPECT_FALSE(env->Healthy());
    {  // MuJoCo itself flagged it (and reset its data, which is why the counters are read)
      const mjData& d = dynamic_cast<const MujocoEnv&>(*env).Data();
      EXPECT_GT(d.warning[mjWARN_BADQACC].number + d.warning[mjWARN_BADQVEL].number, 0);
    }
    EXPECT_TRUE(env->Step(zero).diverged);  // sticky until the state is replaced
    // A rollout reports it as data: diverged, unsafe, robustness -inf.
    const Spec spec = Spec::Parse(s.default_spec, s.variables);
    env->SetState(x);
    ActContext ctx;
    RolloutWorkspace work(s);
    RolloutOptions opts;
    opts.steps = 5;
    const auto zero_policy = ResolvePolicy("zero", *env);
    const EpisodeResult er = RunEpisode(*env, *zero_policy, spec, opts, ctx, work);
    EXPECT_TRUE(er.diverged);
    EXPECT_FALSE(er.safe);
    EXPECT_EQ(er.min_robustness, -std::numeric_limits<double>::infinity());
    // A non-finite state is unhealthy at once and stays so through a step.
    x[0] = std::nan("");
    env->SetState(x);
    EXPECT_FALSE(env->Healthy());
    EXPECT_TRUE(env->Step(zero).diverged);
    // A valid state heals it.
    env->Reset(2);
    EXPECT_TRUE(env->Healthy());
    EXPECT_FALSE(env->Step(zero).diverged);
    // A NaN action is flagged too, and never reaches MuJoCo (which would zero it with a
    // warning): the env stays where it was (docs/reliability.md).
    std::vector<double> nan_action(s.ActionDim(), 0.0);
    nan_action[0] = std::nan("");
    EXPECT_TRUE(env->Step(nan_action).diverged);
    EXPECT_TRUE(env->Healthy());
  }
}

TEST(MujocoEnvs, ResetNoiseIsSeededAndWithinGymnasiumBounds) {
  for (const char* name : kRobots) {
    SCOPED_TRACE(name);
    auto env = Make(name);
    const EnvSpec& s = env->Spec();
    std::vector<double> a(s.StateDim()), b(s.StateDim()), c(s.StateDim());
    env->Reset(11);
    env->GetState(a);
    env->Reset(12);
    env->GetState(c);
    env->Reset(11);
    env->GetState(b);
    EXPECT_EQ(a, b);
    EXPECT_NE(a, c);
    const mjModel& m = env->Model();
    for (int i = 0; i < m.nq; ++i) {
      if (std::isfinite(s.initial_set.high[i]) && s.state_names[i].find("_q") == std::string::npos) {
        EXPECT_LE(a[i], s.initial_set.high[i]);
        EXPECT_GE(a[i], s.initial_set.low[i]);
      }
    }
    for (int adr : env->Setup().free_quat_adr) {
      EXPECT_NEAR(std::hypot(std::hypot(a[adr], a[adr + 1]), std::hypot(a[adr + 2], a[adr + 3])), 1.0, 1e-15);
      EXPECT_GT(std::abs(a[adr] - 1.0) + std::abs(a[adr + 1]), 1e-6);  // the noise reached the quaternion
    }
  }
  // Hopper: all 12 coordinates within U(+-5e-3) of (qpos0, 0).
  auto hopper = Make("hopper");
  hopper->Reset(99);
  std::vector<double> x(12);
  hopper->GetState(x);
  for (int i = 0; i < 12; ++i) EXPECT_LE(std::abs(x[i] - (i == 1 ? 1.25 : 0.0)), 5e-3) << i;
}

TEST(MujocoEnvs, PerturbationsStayInTangentSpace) {
  auto env = Make("humanoid");
  env->Reset(5);
  const EnvSpec& s = env->Spec();
  const std::vector<int> rot = ResolveAttackDims(s, {"qpos:root_rx", "qpos:root_ry", "qpos:root_rz"});
  std::vector<double> before(s.StateDim()), after(s.StateDim()), av0(s.AttackDim()), av1(s.AttackDim());
  env->GetState(before);
  env->GetAttackVector(av0);
  const std::vector<double> w = {0.3, -0.2, 0.1};
  env->Perturb(rot, w);
  env->GetState(after);
  // q' = q * exp(w) with exp(w) = (cos(|w|/2), sin(|w|/2) w/|w|), and |q'| = 1.
  const double a = std::sqrt(0.14), c = std::cos(a / 2), sn = std::sin(a / 2) / a;
  const double* q = before.data() + 3;
  const double e[4] = {c, sn * w[0], sn * w[1], sn * w[2]};
  const double expect[4] = {
      q[0] * e[0] - q[1] * e[1] - q[2] * e[2] - q[3] * e[3], q[0] * e[1] + q[1] * e[0] + q[2] * e[3] - q[3] * e[2],
      q[0] * e[2] - q[1] * e[3] + q[2] * e[0] + q[3] * e[1], q[0] * e[3] + q[1] * e[2] - q[2] * e[1] + q[3] * e[0]};
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(after[3 + k], expect[k], 1e-14);
  double norm = 0;
  for (int k = 3; k < 7; ++k) norm += after[k] * after[k];
  EXPECT_NEAR(norm, 1.0, 1e-15);
  for (int i = 0; i < s.StateDim(); ++i) {
    if (i < 3 || i >= 7) {
      EXPECT_EQ(before[i], after[i]) << s.state_names[i];
    }
  }
  // Scalar dims move by exactly delta, and the spec variables see the new state.
  auto hopper = Make("hopper");
  hopper->Reset(1);
  const EnvSpec& hs = hopper->Spec();
  std::vector<double> v0(hs.NumVars()), v1(hs.NumVars());
  hopper->Variables(v0);
  const std::vector<int> dims = ResolveAttackDims(hs, {"qpos:rootz", "qpos:rooty", "qvel:foot_joint"});
  hopper->Perturb(dims, std::vector<double>{-0.5, 0.25, 3.0});
  hopper->Variables(v1);
  const int z = IndexOf(hs.variables, "z"), pitch = IndexOf(hs.variables, "pitch");
  EXPECT_NEAR(v1[z], v0[z] - 0.5, 1e-12);
  EXPECT_NEAR(v1[pitch], v0[pitch] + 0.25, 1e-12);
  EXPECT_EQ(v1[IndexOf(hs.variables, "v_foot_joint")], v0[IndexOf(hs.variables, "v_foot_joint")] + 3.0);
  // The attack vector is a chart: SetAttackVector(GetAttackVector()) is the identity.
  env->GetAttackVector(av1);
  EXPECT_NEAR(av1[3] - av0[3], 0.3, 0.02);  // near identity orientation the chart is ~additive
  env->SetAttackVector(av1);
  std::vector<double> again(s.StateDim());
  env->GetState(again);
  for (int i = 0; i < s.StateDim(); ++i) EXPECT_NEAR(again[i], after[i], 1e-14) << s.state_names[i];
}

TEST(MujocoEnvs, SpecVariablesFollowThePaperConventions) {
  // Hopper upright at qpos0: z = 1.25, pitch = 0, no floor contact; the paper spec holds.
  auto hopper = Make("hopper");
  const EnvSpec& hs = hopper->Spec();
  std::vector<double> x(12, 0.0), v(hs.NumVars());
  x[1] = 1.25;
  hopper->SetState(x);
  hopper->Variables(v);
  EXPECT_DOUBLE_EQ(v[IndexOf(hs.variables, "z")], 1.25);
  EXPECT_DOUBLE_EQ(v[IndexOf(hs.variables, "pitch")], 0.0);
  EXPECT_EQ(v[IndexOf(hs.variables, "contact_foot")], 0.0);
  EXPECT_TRUE(Spec::Parse(hs.default_spec, hs.variables).Holds(v));
  // Bullet pitch = asin(sin(theta)) for a rotation theta about +y.
  x[2] = 2.0;
  hopper->SetState(x);
  hopper->Variables(v);
  EXPECT_NEAR(v[IndexOf(hs.variables, "pitch")], std::numbers::pi - 2.0, 1e-12);
  // Lowered until the foot capsule (radius 0.06, 0.04 above the floor) touches the floor.
  x[2] = 0.0;
  x[1] = 1.25 - 0.045;
  hopper->SetState(x);
  hopper->Variables(v);
  EXPECT_EQ(v[IndexOf(hs.variables, "contact_foot")], 1.0);
  EXPECT_EQ(v[IndexOf(hs.variables, "contact_leg")], 0.0);

  // HalfCheetah after 100 zero-control steps stands on its feet (2 contacts): safe; flipped
  // upside down (rooty = pi) the Euler pitch is ~0 and the paper spec still holds, while the
  // hinge-pitch variant fails.
  auto cheetah = Make("half-cheetah");
  const EnvSpec& cs = cheetah->Spec();
  std::vector<double> cx(18, 0.0), cv(cs.NumVars());
  cheetah->SetState(cx);
  const std::vector<double> zero(6, 0.0);
  for (int k = 0; k < 20; ++k) cheetah->Step(zero);
  cheetah->Variables(cv);
  EXPECT_EQ(cv[IndexOf(cs.variables, "contact_bfoot")] + cv[IndexOf(cs.variables, "contact_ffoot")], 2.0);
  EXPECT_TRUE(Spec::Parse(cs.default_spec, cs.variables).Holds(cv));
  cx[2] = std::numbers::pi;
  cheetah->SetState(cx);
  cheetah->Variables(cv);
  EXPECT_NEAR(cv[IndexOf(cs.variables, "pitch")], 0.0, 1e-12);
  EXPECT_TRUE(Spec::Parse(cs.default_spec, cs.variables).Holds(cv));
  EXPECT_FALSE(Spec::Parse(cs.specs.at("paper-hinge-pitch"), cs.variables).Holds(cv));
  // Shin on the floor: unsafe.
  cx[2] = 0.0;
  cx[1] = -0.35;
  cheetah->SetState(cx);
  cheetah->Variables(cv);
  EXPECT_EQ(cv[IndexOf(cs.variables, "contact_bshin")], 1.0);
  EXPECT_FALSE(Spec::Parse(cs.default_spec, cs.variables).Holds(cv));

  // Humanoid z is the torso COM height (1.43466 at qpos0), not the root height 1.4.
  auto humanoid = Make("humanoid");
  const EnvSpec& us = humanoid->Spec();
  std::vector<double> ux(47, 0.0), uv(us.NumVars());
  std::copy(humanoid->Model().qpos0, humanoid->Model().qpos0 + 24, ux.begin());
  humanoid->SetState(ux);
  humanoid->Variables(uv);
  EXPECT_NEAR(uv[IndexOf(us.variables, "z")], 1.43466259111, 1e-10);
  EXPECT_EQ(uv[IndexOf(us.variables, "root_z")], 1.4);
  // Rolled by 0.4 rad about x: roll = 0.4, pitch = yaw = 0.
  ux[3] = std::cos(0.2), ux[4] = std::sin(0.2);
  humanoid->SetState(ux);
  humanoid->Variables(uv);
  EXPECT_NEAR(uv[IndexOf(us.variables, "roll")], 0.4, 1e-12);
  EXPECT_NEAR(uv[IndexOf(us.variables, "pitch")], 0.0, 1e-12);
  EXPECT_NEAR(uv[IndexOf(us.variables, "yaw")], 0.0, 1e-12);
}

TEST(MujocoEnvs, HealthSpecAgreesWithGymnasiumTermination) {
  for (const char* name : kRobots) {
    SCOPED_TRACE(name);
    auto env = Make(name);
    const EnvSpec& s = env->Spec();
    const Spec health = Spec::Parse(s.SpecText("health"), s.variables);
    std::vector<double> a(s.ActionDim()), v(s.NumVars());
    Rng rng(4);
    int unhealthy = 0;
    env->Reset(8);
    const int steps = std::string(name) == "humanoid" ? 40 : 150;
    for (int k = 0; k < steps; ++k) {
      RandomAction(rng, s, a);
      const StepResult r = env->Step(a);
      env->Variables(v);
      EXPECT_EQ(health.Holds(v), env->GymnasiumHealthy()) << "step " << k;
      EXPECT_EQ(r.terminated, std::string(name) != "half-cheetah" && !env->GymnasiumHealthy());
      unhealthy += env->GymnasiumHealthy() ? 0 : 1;
    }
    if (std::string(name) != "half-cheetah") {
      EXPECT_GT(unhealthy, 0) << "the random policy should fall";
    }
  }
}

TEST(MujocoEnvs, PaperHealthOptionTerminatesWhereThePaperSpecFails) {
  // The same actions on two hoppers: with health=paper a step is healthy iff Gymnasium's rule
  // and the paper's spec both hold, and the healthy reward (1) follows. The actions are those
  // of zoo/hopper-ppo/stage1.policy (trained on Gymnasium's rules), whose gait drops the torso
  // below z = 0.8 while Gymnasium's rule holds.
  // A third hopper with fall_penalty=250 earns the paper hopper's reward minus 250 on the step
  // that ends the episode, and the same reward elsewhere.
  auto gym = Make("hopper");
  auto paper = MakeEnv("hopper", {{"health", "paper"}});
  auto penalised = MakeEnv("hopper", {{"health", "paper"}, {"fall_penalty", "250"}});
  EXPECT_EQ(paper->Spec().options.at("health"), "paper");
  EXPECT_EQ(paper->Spec().options.count("fall_penalty"), 0u);
  EXPECT_EQ(penalised->Spec().options.at("fall_penalty"), "250");
  const auto policy = LoadMlpPolicy(std::string(ADVSHIELD_SOURCE_DIR) + "/zoo/hopper-ppo/stage1.policy", *gym);
  const EnvSpec& s = gym->Spec();
  const Spec spec = Spec::Parse(s.default_spec, s.variables);
  std::vector<double> o(s.ObsDim()), a(3), v(s.NumVars());
  ActContext ctx;
  int paper_only = 0;
  for (uint64_t episode = 0; episode < 5 && paper_only == 0; ++episode) {
    gym->Reset(episode);
    paper->Reset(episode);
    penalised->Reset(episode);
    for (int k = 0; k < 1000; ++k) {
      gym->Observe(o);
      policy->Act(o, a, ctx);
      const StepResult rg = gym->Step(a);
      const StepResult rp = paper->Step(a);
      const StepResult rf = penalised->Step(a);
      EXPECT_EQ(rf.terminated, rp.terminated) << "step " << k;
      EXPECT_NEAR(rp.reward - rf.reward, rp.terminated ? 250.0 : 0.0, 1e-9) << "step " << k;
      gym->Variables(v);
      const bool both = gym->GymnasiumHealthy() && spec.Holds(v);
      EXPECT_EQ(rp.terminated, !both) << "step " << k;
      EXPECT_NEAR(rg.reward - rp.reward, gym->GymnasiumHealthy() && !both ? 1.0 : 0.0, 1e-12) << "step " << k;
      if (gym->GymnasiumHealthy() && !both) ++paper_only;
      if (rp.terminated || rg.terminated) break;
    }
  }
  EXPECT_GT(paper_only, 0) << "stage1.policy should pass below z = 0.8 while Gymnasium still calls it healthy";
  EXPECT_THROW(MakeEnv("hopper", {{"health", "strict"}}), InputError);
  // A penalty needs the paper's rule, and must be a number >= 0; the message names the value.
  for (const EnvOptions& bad : std::vector<EnvOptions>{{{"fall_penalty", "10"}},
                                                       {{"health", "paper"}, {"fall_penalty", "-1"}},
                                                       {{"health", "paper"}, {"fall_penalty", "ten"}}}) {
    try {
      MakeEnv("hopper", bad);
      ADD_FAILURE() << "no error for fall_penalty=" << bad.at("fall_penalty");
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(bad.at("fall_penalty")), std::string::npos) << e.what();
    }
  }
}

TEST(MujocoEnvs, LoadErrorsCarryMujocosMessage) {
  const std::string path = ::testing::TempDir() + "/advshield_bad_model.xml";
  {
    std::ofstream f(path);
    f << "<mujoco><worldbody><geom type=\"sphere\" size=\"0.1\" bogus=\"1\"/></worldbody></mujoco>\n";
  }
  try {
    LoadMjModel(path);
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("cannot load MuJoCo model"), std::string::npos) << msg;
    EXPECT_NE(msg.find("bogus"), std::string::npos) << msg;  // MuJoCo names the attribute
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  }
  std::remove(path.c_str());
  EXPECT_THROW(FindDataFile("mujoco/no_such_robot.xml"), InputError);
  // The executable-relative fallback works on its own: with the usual build directory
  // <source>/build, this test binary's <exe>/../data is the source tree's data/ directory.
  const std::vector<std::string> dirs = DataSearchDirs();
  ASSERT_EQ(dirs.size(), 4u);
  EXPECT_EQ(dirs[0], ADVSHIELD_DATA_DIR);
  const std::filesystem::path exe_dir = std::filesystem::read_symlink("/proc/self/exe").parent_path();
  if (exe_dir == std::filesystem::path(ADVSHIELD_SOURCE_DIR "/build").lexically_normal()) {
    EXPECT_EQ(dirs[3], std::filesystem::path(ADVSHIELD_SOURCE_DIR "/data").lexically_normal().string());
    std::ifstream via_exe(dirs[3] + "/mujoco/hopper.xml");
    EXPECT_TRUE(via_exe.good()) << dirs[3];
  }
  EXPECT_NE(FindDataFile("mujoco/hopper.xml").find("data/mujoco/hopper.xml"), std::string::npos);
}

TEST(MujocoEnvs, ParallelRolloutsDoNotDependOnThreadCount) {
  auto env = MakeEnv("hopper");
  const Spec spec = Spec::Parse(env->Spec().default_spec, env->Spec().variables);
  const auto policy = ResolvePolicy("random", *env);
  BatchOptions o;
  o.episodes = 6;
  o.seed = 3;
  o.rollout.steps = 100;
  o.threads = 1;
  const auto a = RunEpisodes(*env, *policy, spec, o);
  o.threads = 2;
  const auto b = RunEpisodes(*env, *policy, spec, o);
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].ret, b[i].ret);
    EXPECT_EQ(a[i].min_robustness, b[i].min_robustness);
    EXPECT_EQ(a[i].final_state, b[i].final_state);
  }
}

}  // namespace
}  // namespace advshield
