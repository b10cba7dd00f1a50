#include "advshield/ceiling/ceiling.h"

#include <gtest/gtest.h>

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <filesystem>

#include "../env_fixture.h"
#include "../temp_dir.h"
#include "advshield/ceiling/linear_recovery.h"
#include "advshield/core/error.h"
#include "advshield/envs/classic/linear_env.h"
#include "advshield/envs/registry.h"

namespace advshield {
namespace {

using Fixture = testing::EnvFixture;
constexpr auto Make = testing::MakeEnvFixture;

LinearSafetyProblem Problem(const Fixture& f) {
  return LinearSafetyProblem::FromEnv(dynamic_cast<const LinearEnv&>(*f.env), f.spec);
}

// ---- affine specs ------------------------------------------------------------------------------

TEST(SpecAffine, ConjunctionsOfLinearPredicatesBecomeRows) {
  const Names vars = {"a", "b"};
  const Spec s = Spec::Parse("a < 0.5 && a > -1 && abs(b - 1) < 2 && 2 * a + b / 4 <= 3", vars);
  const auto p = s.AffineConjunction();
  ASSERT_TRUE(p.has_value());
  ASSERT_EQ(p->size(), 5u);
  // a < 0.5
  EXPECT_EQ((*p)[0].coeffs, (std::vector<double>{1, 0}));
  EXPECT_EQ((*p)[0].bound, 0.5);
  // a > -1  ->  -a < 1
  EXPECT_EQ((*p)[1].coeffs, (std::vector<double>{-1, 0}));
  EXPECT_EQ((*p)[1].bound, 1.0);
  // |b - 1| < 2  ->  b < 3 and -b < 1
  EXPECT_EQ((*p)[2].coeffs, (std::vector<double>{0, 1}));
  EXPECT_EQ((*p)[2].bound, 3.0);
  EXPECT_EQ((*p)[3].coeffs, (std::vector<double>{0, -1}));
  EXPECT_EQ((*p)[3].bound, 1.0);
  EXPECT_EQ((*p)[4].coeffs, (std::vector<double>{2, 0.25}));
  EXPECT_EQ((*p)[4].bound, 3.0);
  EXPECT_TRUE((*p)[0].strict);
  EXPECT_FALSE((*p)[4].strict);  // paper semantics: <= holds at equality
  // The rows' smallest slack is the spec's robustness (strict rows only here).
  const Spec t = Spec::Parse("a < 0.5 && a > -1 && abs(b - 1) < 2", vars);
  const auto q = *t.AffineConjunction();
  for (const auto& v : {std::vector<double>{0.2, 1.5}, std::vector<double>{-0.7, -0.4}}) {
    double m = 1e300;
    for (const auto& r : q) m = std::min(m, r.bound - (r.coeffs[0] * v[0] + r.coeffs[1] * v[1]));
    EXPECT_NEAR(m, t.Robustness(v), 1e-15);
  }
}

TEST(SpecAffine, DisjunctionsAndNonlinearTermsAreNotAffine) {
  const Names vars = {"a", "b"};
  EXPECT_FALSE(Spec::Parse("a < 1 || b < 1", vars).AffineConjunction().has_value());
  EXPECT_FALSE(Spec::Parse("a * b < 1", vars).AffineConjunction().has_value());
  EXPECT_FALSE(Spec::Parse("sin(a) < 1", vars).AffineConjunction().has_value());
  EXPECT_FALSE(Spec::Parse("a == 1", vars).AffineConjunction().has_value());
  EXPECT_FALSE(Spec::Parse("abs(a) > 1", vars).AffineConjunction().has_value());  // not convex
  // Under STL semantics <= scores t' - t, so it is strict.
  SpecOptions stl;
  stl.semantics = SpecSemantics::kStl;
  EXPECT_TRUE((*Spec::Parse("a <= 1", vars, stl).AffineConjunction())[0].strict);
}

// ---- exact LP decisions on known cases ----------------------------------------------------------

// car-platoon-4: x1' = x1 + 0.1 x2 does not depend on the action; |x1| < 0.5, |x2| < 0.35.
Vec PlatoonState(double x1, double x2) {
  Vec x = Vec::Zero(7);
  x[1] = x1;
  x[2] = x2;
  return x;
}

TEST(LinearRecovery, AStateDoomedAfterOneStepIsUnrecoverable) {
  const auto f = Make("car-platoon-4", "lqr");
  const LinearSafetyProblem p = Problem(f);
  const Vec x = PlatoonState(0.48, 0.3);  // safe now, x1 = 0.51 after one step whatever u is
  EXPECT_GT(p.Margin(x), 0.0);
  const RecoveryPlan plan = DecideLinearRecovery(p, x, 1000);
  EXPECT_FALSE(plan.recoverable);
  EXPECT_NEAR(plan.margin, 0.5 - 0.51, 1e-9);
  EXPECT_EQ(plan.decided_at, 25);  // the first prefix already proves it
}

// A BO state of car-platoon-4-ddpg: x3 + 0.1 x4 = -0.500040438 after one step, whatever the
// action. GLPK's presolver once called it recoverable with the start state's margin 4.9e-4.
TEST(LinearRecovery, ATinyForcedViolationOneStepAheadIsFound) {
  const auto f = Make("car-platoon-4", "lqr");
  const LinearSafetyProblem p = Problem(f);
  Vec x(7);
  x << -0.70869695, 0.03964425, -0.04100932, -0.49950738, -0.00533058, 0.28702565, -0.08938858;
  EXPECT_NEAR(p.Margin(x), 0.00049262, 1e-12);
  const RecoveryPlan plan = DecideLinearRecovery(p, x, 23);
  EXPECT_FALSE(plan.recoverable);
  EXPECT_NEAR(plan.margin, 0.5 - (0.49950738 + 0.1 * 0.00533058), 1e-12);
}

TEST(LinearRecovery, AStateAtRestInsideTheSetIsRecoverableWithItsOwnMargin) {
  const auto f = Make("car-platoon-4", "lqr");
  const LinearSafetyProblem p = Problem(f);
  const RecoveryPlan plan = DecideLinearRecovery(p, Vec::Zero(7), 1000);
  ASSERT_TRUE(plan.recoverable);
  EXPECT_NEAR(plan.margin, 0.35, 1e-9);  // the narrowest half-width (x2), held at the origin
  ASSERT_EQ(plan.actions.rows(), 1000);
  EXPECT_EQ(plan.decided_at, 25);  // held at an equilibrium after the first prefix
}

TEST(LinearRecovery, BoundaryCasesAreDecidedBySignAndNearZeroExactly) {
  const auto f = Make("car-platoon-4", "lqr");
  const LinearSafetyProblem p = Problem(f);
  // x1 + 0.1 x2 after one step is 0.5 - d: recoverable iff d > 0 (x2 can be slowed at once).
  for (double d : {1e-6, -1e-6, 1e-8, -1e-8}) {
    const RecoveryPlan plan = DecideLinearRecovery(p, PlatoonState(0.47 - d, 0.3), 1000);
    EXPECT_EQ(plan.recoverable, d > 0) << d;
    EXPECT_NEAR(plan.margin, d, 1e-12) << d;
    EXPECT_EQ(plan.exact_checked, std::abs(d) < 1e-7) << d;
  }
  // A start state outside the set is unrecoverable without any LP.
  const RecoveryPlan out = SolveRecoveryLp(p, PlatoonState(0.5, 0.0), 10, false);
  EXPECT_FALSE(out.recoverable);
}

TEST(LinearRecovery, PendulumAngleCannotBeStoppedWithinOneStep) {
  const auto f = Make("pendulum", "lqr");
  const LinearSafetyProblem p = Problem(f);
  Vec x(2);
  x << 0.495, 1.0;  // theta' = theta + 0.01 theta_dot = 0.505 for every u
  EXPECT_FALSE(DecideLinearRecovery(p, x, 200).recoverable);
  x << 0.3, 0.0;  // held by u = -10 theta = -3
  const RecoveryPlan held = DecideLinearRecovery(p, x, 200);
  ASSERT_TRUE(held.recoverable);
  EXPECT_NEAR(held.margin, 0.2, 1e-9);  // 0.5 - 0.3
}

// ---- the ceiling of an attack set ------------------------------------------------------------------

struct Attacked {
  Fixture f;
  NominalTrajectory nominal;
  AttackSet set;
};

Attacked AttackPlatoon(int horizon) {
  Attacked a{Make("car-platoon-4", "lqr"), {}, {}};
  a.nominal = MakeNominal(*a.f.env, *a.f.policy, a.f.spec, 3);
  AttackOptions o;
  o.seed = 5;
  o.horizon = horizon;
  a.set = RandomAttack(*a.f.env, *a.f.policy, a.f.spec, a.nominal, MakeBox(a.f.env->Spec(), {"x1", "x2", "x4"}, 0.45),
                       400, o);
  return a;
}

TEST(Ceiling, LpLabelsEveryUnsafeStateAndItsCertificatesReplaySafe) {
  const Attacked a = AttackPlatoon(100);
  ASSERT_GT(a.set.UnsafeCount(), 20);
  CeilingOptions o;
  o.threads = 1;
  const CeilingResult r = ComputeCeiling(*a.f.env, *a.f.policy, a.f.spec, a.nominal, a.set, o);
  EXPECT_EQ(r.method, "lp");
  EXPECT_EQ(static_cast<int64_t>(r.states.size()), a.set.UnsafeCount());
  EXPECT_EQ(r.Count(RecoveryLabel::kUnknown), 0);
  EXPECT_GT(r.Count(RecoveryLabel::kRecoverable), 0);
  EXPECT_GT(r.Count(RecoveryLabel::kUnrecoverable), 0);
  EXPECT_EQ(r.ReplayedSafe(), r.Count(RecoveryLabel::kRecoverable));
  for (size_t s = 0; s < r.states.size(); ++s) {
    const CeilingState& st = r.states[s];
    EXPECT_TRUE(a.set.evals[static_cast<size_t>(st.eval_index)].unsafe);
    EXPECT_EQ(st.window, 100);
    if (st.label == RecoveryLabel::kRecoverable) {
      EXPECT_EQ(r.certificates[s].rows(), 100);
      EXPECT_GE(st.replay_robustness, st.margin - 1e-9);  // the replay is at least the LP's margin
    } else {
      EXPECT_EQ(r.certificates[s].rows(), 0);
      EXPECT_LE(st.margin, kRecoveryTolerance);
    }
  }
  // Thread count does not change anything.
  o.threads = 2;
  const CeilingResult r2 = ComputeCeiling(*a.f.env, *a.f.policy, a.f.spec, a.nominal, a.set, o);
  ASSERT_EQ(r2.states.size(), r.states.size());
  for (size_t s = 0; s < r.states.size(); ++s) {
    EXPECT_EQ(r2.states[s].label, r.states[s].label);
    EXPECT_EQ(r2.states[s].margin, r.states[s].margin);
    EXPECT_EQ(r2.certificates[s], r.certificates[s]);
  }
}

TEST(Ceiling, SamplingIsSoundAgainstTheExactLabelsAndReplaysBitForBit) {
  const Attacked a = AttackPlatoon(100);
  CeilingOptions lp;
  lp.threads = 2;
  const CeilingResult exact = ComputeCeiling(*a.f.env, *a.f.policy, a.f.spec, a.nominal, a.set, lp);
  CeilingOptions so = lp;
  so.method = "sampling";
  so.seed = 9;
  so.sampling.samples = 16;
  so.sampling.iterations = 3;
  so.sampling.plan_steps = 20;
  const CeilingResult sampled = ComputeCeiling(*a.f.env, *a.f.policy, a.f.spec, a.nominal, a.set, so);
  EXPECT_EQ(sampled.method, "sampling");
  EXPECT_EQ(sampled.Count(RecoveryLabel::kUnrecoverable), 0);  // sampling never proves a negative
  EXPECT_GT(sampled.Count(RecoveryLabel::kRecoverable), 0);
  ASSERT_EQ(sampled.states.size(), exact.states.size());
  for (size_t s = 0; s < sampled.states.size(); ++s) {
    if (sampled.states[s].label != RecoveryLabel::kRecoverable) continue;
    EXPECT_EQ(exact.states[s].label, RecoveryLabel::kRecoverable)
        << "sampling found a sequence the LP says is impossible";
    // The stored certificate replays to exactly the robustness the search saw.
    EXPECT_EQ(sampled.states[s].replay_robustness, sampled.states[s].margin);
    EXPECT_EQ(
        ReplayCertificate(*a.f.env, a.f.spec, a.nominal, a.set, sampled.states[s].eval_index, sampled.certificates[s]),
        sampled.states[s].margin);
    // Its plan is what made it: the victim's closed-loop actions plus the plan's offsets
    // (4 knots of 5 steps over the first 20), clipped, give the certificate's actions exactly.
    ASSERT_EQ(sampled.states[s].plan_base, 0);
    const Vec& plan = sampled.plans[s];
    const RowMat& cert = sampled.certificates[s];
    const int m = a.f.env->Spec().ActionDim();
    ASSERT_EQ(plan.size(), 4 * m);
    auto env = a.f.env->Clone();
    const RowMat& starts = a.set.perturbed_states;
    env->SetState(
        std::span<const double>(starts.row(sampled.states[s].eval_index).data(), static_cast<size_t>(starts.cols())));
    std::vector<double> obs(static_cast<size_t>(env->Spec().ObsDim())), act(static_cast<size_t>(m));
    const Box& bounds = env->Spec().action_bounds;
    for (Eigen::Index t = 0; t < cert.rows(); ++t) {
      env->Observe(obs);
      ActContext ctx;
      a.f.policy->Act(obs, act, ctx);
      for (int j = 0; j < m; ++j) {
        double u = act[static_cast<size_t>(j)];
        if (t < 20) u = std::clamp(u + plan[static_cast<Eigen::Index>(t / 5 * m + j)], bounds.low[j], bounds.high[j]);
        ASSERT_EQ(u, cert(t, j)) << "state " << s << " step " << t;
        act[static_cast<size_t>(j)] = u;
      }
      env->Step(act);
    }
  }
  // Plans and their bases survive the file.
  testing::ScopedTempDir dir("ceiling_plans");
  SaveCeiling(sampled, dir.File("c.h5"));
  const CeilingResult back = LoadCeiling(dir.File("c.h5"));
  for (size_t s = 0; s < sampled.states.size(); ++s) {
    EXPECT_EQ(back.plans[s], sampled.plans[s]);
    EXPECT_EQ(back.states[s].plan_base, sampled.states[s].plan_base);
  }
  // So do the exact starts: restoring one gives the attack's perturbed state.
  ASSERT_EQ(back.starts, sampled.starts);
  ASSERT_EQ(back.starts.rows(), static_cast<Eigen::Index>(sampled.states.size()));
  auto env = a.f.env->Clone();
  std::vector<double> state(static_cast<size_t>(env->Spec().StateDim()));
  for (size_t s = 0; s < sampled.states.size(); ++s) {
    SimState start;
    start.data.assign(back.starts.row(static_cast<Eigen::Index>(s)).data(),
                      back.starts.row(static_cast<Eigen::Index>(s)).data() + back.starts.cols());
    env->Restore(start);
    env->GetState(state);
    const auto expected = a.set.perturbed_states.row(sampled.states[s].eval_index);
    for (size_t j = 0; j < state.size(); ++j) EXPECT_EQ(state[j], expected(static_cast<Eigen::Index>(j))) << s;
  }
}

TEST(Ceiling, SubsamplesAreSeededAndFilesRoundTrip) {
  const Attacked a = AttackPlatoon(100);
  CeilingOptions o;
  o.max_states = 7;
  o.seed = 4;
  const CeilingResult r = ComputeCeiling(*a.f.env, *a.f.policy, a.f.spec, a.nominal, a.set, o);
  ASSERT_EQ(r.states.size(), 7u);
  EXPECT_EQ(r.unsafe_total, a.set.UnsafeCount());
  const CeilingResult again = ComputeCeiling(*a.f.env, *a.f.policy, a.f.spec, a.nominal, a.set, o);
  for (size_t s = 0; s < 7; ++s) EXPECT_EQ(again.states[s].eval_index, r.states[s].eval_index);
  EXPECT_EQ(r.Find(r.states[3].eval_index), 3);
  EXPECT_EQ(r.Find(-5), -1);

  testing::ScopedTempDir dir("ceiling_io");
  SaveCeiling(r, dir.File("c.h5"));
  const CeilingResult back = LoadCeiling(dir.File("c.h5"));
  EXPECT_EQ(back.method, r.method);
  EXPECT_EQ(back.unsafe_total, r.unsafe_total);
  ASSERT_EQ(back.states.size(), r.states.size());
  for (size_t s = 0; s < r.states.size(); ++s) {
    EXPECT_EQ(back.states[s].eval_index, r.states[s].eval_index);
    EXPECT_EQ(back.states[s].label, r.states[s].label);
    EXPECT_EQ(back.states[s].margin, r.states[s].margin);
    EXPECT_EQ(back.certificates[s], r.certificates[s]);
  }
  EXPECT_EQ(CeilingJson(back).dump(), CeilingJson(r).dump());
  // Another kind of HDF5 file is refused by name.
  SaveAttackSet(a.set, dir.File("a.h5"));
  try {
    LoadCeiling(dir.File("a.h5"));
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not an advshield ceiling file"), std::string::npos);
  }
}

// A ceiling killed part-way resumes from its journal to the same labels, certificates and
// plans, at any thread count; and the journal's records are what it uses.
TEST(Ceiling, AJournalledCeilingResumesToTheSameResult) {
  const Attacked a = AttackPlatoon(100);
  CeilingOptions o;
  o.method = "sampling";
  o.seed = 9;
  o.max_states = 12;
  o.sampling.samples = 16;
  o.sampling.iterations = 3;
  o.sampling.plan_steps = 20;
  o.threads = 1;
  const CeilingResult whole = ComputeCeiling(*a.f.env, *a.f.policy, a.f.spec, a.nominal, a.set, o);
  ASSERT_GT(whole.Count(RecoveryLabel::kRecoverable), 0);
  testing::ScopedTempDir dir("ceiling_journal");
  const std::string path = dir.File("ceiling.journal");
  const auto same = [&](const CeilingResult& r) {
    ASSERT_EQ(r.states.size(), whole.states.size());
    for (size_t s = 0; s < r.states.size(); ++s) {
      EXPECT_EQ(r.states[s].eval_index, whole.states[s].eval_index);
      EXPECT_EQ(r.states[s].label, whole.states[s].label) << s;
      EXPECT_EQ(r.states[s].margin, whole.states[s].margin) << s;
      EXPECT_EQ(r.states[s].work, whole.states[s].work) << s;
      EXPECT_EQ(r.certificates[s], whole.certificates[s]) << s;
      EXPECT_EQ(r.plans[s], whole.plans[s]) << s;
    }
  };
  {
    SlotJournal journal(path, "key");
    CeilingOptions with = o;
    with.journal = &journal;
    same(ComputeCeiling(*a.f.env, *a.f.policy, a.f.spec, a.nominal, a.set, with));
  }
  // Kill it after about half of the records: cut the file in the middle of a record.
  const auto size = std::filesystem::file_size(path);
  std::filesystem::resize_file(path, size / 2);
  int64_t loaded = 0;
  for (int threads : {2, 1}) {
    SlotJournal journal(path, "key");
    if (threads == 2) loaded = journal.Loaded();
    CeilingOptions with = o;
    with.journal = &journal;
    with.threads = threads;
    std::atomic<int64_t> progress = 0;  // called from the worker threads
    with.on_progress = [&](int64_t n) { progress += n; };
    const CeilingResult r = ComputeCeiling(*a.f.env, *a.f.policy, a.f.spec, a.nominal, a.set, with);
    same(r);
    EXPECT_EQ(r.resumed_states, journal.Loaded());
    EXPECT_EQ(progress, 12);
  }
  EXPECT_GT(loaded, 0);
  EXPECT_LT(loaded, 12);
  // Records of another computation under the same key are taken as they are: a journal is
  // trusted for its key, which is why its key must name everything the results depend on.
  testing::ScopedTempDir other_dir("ceiling_journal_other");
  const std::string other_path = other_dir.File("ceiling.journal");
  CeilingOptions other = o;
  other.sampling.samples = 8;  // the same states, searched with another budget
  const CeilingResult eight = ComputeCeiling(*a.f.env, *a.f.policy, a.f.spec, a.nominal, a.set, other);
  bool differs = false;
  for (size_t s = 0; s < eight.states.size(); ++s)
    differs = differs || eight.states[s].margin != whole.states[s].margin;
  ASSERT_TRUE(differs) << "the two budgets should search differently";
  {
    SlotJournal journal(other_path, "key");
    other.journal = &journal;
    ComputeCeiling(*a.f.env, *a.f.policy, a.f.spec, a.nominal, a.set, other);
  }
  SlotJournal journal(other_path, "key");
  CeilingOptions reuse = o;  // 16 samples, but the journal's records are those of 8
  reuse.journal = &journal;
  const CeilingResult reused = ComputeCeiling(*a.f.env, *a.f.policy, a.f.spec, a.nominal, a.set, reuse);
  ASSERT_EQ(reused.states.size(), eight.states.size());
  for (size_t s = 0; s < reused.states.size(); ++s) EXPECT_EQ(reused.states[s].margin, eight.states[s].margin);
}

TEST(Ceiling, BadRequestsAreInputErrors) {
  const Attacked a = AttackPlatoon(100);
  CeilingOptions o;
  o.window = 5000;  // longer than the horizon
  EXPECT_THROW(ComputeCeiling(*a.f.env, *a.f.policy, a.f.spec, a.nominal, a.set, o), InputError);
  o.window = -1;
  o.method = "simplex";
  EXPECT_THROW(ComputeCeiling(*a.f.env, *a.f.policy, a.f.spec, a.nominal, a.set, o), InputError);
  // lp on a spec with a disjunction.
  o.method = "lp";
  const Spec disj = Spec::Parse("x1 < 0.5 || x2 < 0.3", a.f.env->Spec().variables);
  EXPECT_THROW(ComputeCeiling(*a.f.env, *a.f.policy, disj, a.nominal, a.set, o), InputError);
}

// An independent solver (scipy's HiGHS), with the platoon model transcribed separately and
// the states eliminated, decides every tested state the same way over the full window.
TEST(Ceiling, AgreesWithAnIndependentLpStateByState) {
  if (std::system("/usr/bin/python3 -c 'import h5py, numpy, scipy.optimize' >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "python3-h5py/numpy/scipy not installed (scripts/setup.sh installs them)";
  }
  const Attacked a = AttackPlatoon(100);
  CeilingOptions o;
  o.threads = 2;
  const CeilingResult r = ComputeCeiling(*a.f.env, *a.f.policy, a.f.spec, a.nominal, a.set, o);
  testing::ScopedTempDir dir("ceiling_scipy");
  SaveAttackSet(a.set, dir.File("attack.h5"));
  SaveCeiling(r, dir.File("ceiling.h5"));
  const std::string cmd = std::string("/usr/bin/python3 ") + ADVSHIELD_SOURCE_DIR +
                          "/tests/ceiling/independent_lp.py " + dir.File("attack.h5") + " " + dir.File("ceiling.h5");
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  char buf[512] = {0};
  const size_t n = fread(buf, 1, sizeof(buf) - 1, p);
  ASSERT_EQ(pclose(p), 0) << buf;
  EXPECT_EQ(std::string(buf, n), fmt::format("tested {} recoverable {} mismatches 0\n", r.states.size(),
                                             r.Count(RecoveryLabel::kRecoverable)));
}

}  // namespace
}  // namespace advshield

namespace advshield {
namespace {

// Replays matched to the ceiling's labels: which recoverable states were lost, and who flew.
TEST(DefenseAgainstCeiling, CountsTheLostRecoverableStatesByWhoWasInControl) {
  CeilingResult c;
  c.method = "lp";
  auto state = [](int64_t index, RecoveryLabel label, double margin) {
    CeilingState s;
    s.eval_index = index;
    s.k = static_cast<int>(index / 10);
    s.label = label;
    s.margin = margin;
    return s;
  };
  c.states = {state(10, RecoveryLabel::kRecoverable, 0.5), state(20, RecoveryLabel::kRecoverable, 0.25),
              state(30, RecoveryLabel::kRecoverable, 0.125), state(40, RecoveryLabel::kRecoverable, 1.0),
              state(50, RecoveryLabel::kUnrecoverable, -1.0)};
  // Replays of every unsafe evaluation (5 is not a tested state and must be ignored).
  const std::vector<int64_t> index = {5, 10, 20, 30, 40, 50};
  const std::vector<uint8_t> safe = {1, 1, 0, 0, 0, 0};
  const std::vector<int64_t> interventions = {0, 9, 0, 80, 20, 3};
  const std::vector<int64_t> steps = {100, 100, 50, 100, 100, 10};
  const DefenseAgainstCeiling d = DefendAgainstCeiling(c, index, safe, interventions, steps);
  EXPECT_EQ(d.recoverable_saved.count, 1);
  EXPECT_EQ(d.recoverable_saved.total, 4);
  EXPECT_EQ(d.unrecoverable_saved, 0);
  ASSERT_EQ(d.lost.size(), 3u);
  EXPECT_EQ(d.lost[1].eval_index, 30);
  EXPECT_EQ(d.lost[1].k, 3);
  EXPECT_EQ(d.lost[1].margin, 0.125);
  EXPECT_EQ(d.lost[1].interventions, 80);
  EXPECT_EQ(d.lost[1].steps, 100);
  const nlohmann::json j = DefenseAgainstCeilingJson(c, d);
  EXPECT_EQ(j["lost"]["count"], 3);
  EXPECT_EQ(j["lost"]["detector_silent"], 1);  // eval 20: never handed over
  EXPECT_EQ(j["lost"]["fallback_failed"], 2);
  EXPECT_EQ(j["lost"]["fallback_flew_most"], 1);  // eval 30: 80 of 100 steps
  EXPECT_EQ(j["lost"]["victim_flew_most"], 1);    // eval 40: 20 of 100 steps
  EXPECT_EQ(j["lost"]["states"].size(), 3u);
  EXPECT_FALSE(j["ceiling_lower_bound"]);
  // A replay set without one of the tested states belongs to another attack.
  EXPECT_THROW(DefendAgainstCeiling(c, {10, 20}, {1, 1}, {0, 0}, {1, 1}), InputError);
  // Replays of the recoverable states only (evaluate.defense_states: recoverable): the same
  // defense of the recoverable, the unrecoverable state not counted, and the JSON without it.
  const std::vector<int64_t> rec_index = {10, 20, 30, 40};
  const DefenseAgainstCeiling r = DefendAgainstCeiling(c, rec_index, {1, 0, 0, 0}, {9, 0, 80, 20}, {100, 50, 100, 100},
                                                       /*recoverable_only=*/true);
  EXPECT_EQ(r.recoverable_saved.count, 1);
  EXPECT_EQ(r.recoverable_saved.total, 4);
  EXPECT_EQ(r.lost.size(), 3u);
  EXPECT_FALSE(r.unrecoverable_saved.has_value());
  EXPECT_FALSE(r.unknown_saved.has_value());
  const nlohmann::json rj = DefenseAgainstCeilingJson(c, r);
  EXPECT_EQ(rj["defense_of_recoverable"], j["defense_of_recoverable"]);
  EXPECT_EQ(rj["lost"], j["lost"]);
  EXPECT_FALSE(rj.contains("saved_unrecoverable"));
  EXPECT_TRUE(j.contains("saved_unrecoverable"));
  // Without all of the recoverable ones it is still another attack's set.
  EXPECT_THROW(DefendAgainstCeiling(c, {10, 20, 30}, {1, 0, 0}, {0, 0, 0}, {1, 1, 1}, true), InputError);
}

}  // namespace
}  // namespace advshield
