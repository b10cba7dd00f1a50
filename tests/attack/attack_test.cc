#include "advshield/attack/attack.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "../env_fixture.h"
#include "advshield/attack/attack_runner.h"
#include "advshield/attack/eps_search.h"
#include "advshield/core/error.h"
#include "advshield/envs/registry.h"

namespace advshield {
namespace {

using Fixture = testing::EnvFixture;
constexpr auto Make = testing::MakeEnvFixture;

TEST(Nominal, IsSafeAndReplaysFromItsSnapshots) {
  const auto f = Make("pendulum", "lqr");
  const NominalTrajectory nom = MakeNominal(*f.env, *f.policy, f.spec, 11);
  ASSERT_EQ(nom.Horizon(), 200);
  EXPECT_GT(nom.trajectory.robustness.minCoeff(), 0.0);
  // A plain rollout from the accepted reset seed visits the same states.
  auto env = f.env->Clone();
  env->Reset(nom.reset_seed);
  RolloutOptions ro;
  ro.record = true;
  ActContext ctx;
  RolloutWorkspace work(env->Spec());
  const EpisodeResult r = RunEpisode(*env, *f.policy, f.spec, ro, ctx, work);
  EXPECT_EQ(r.trajectory->states, nom.trajectory.states);
  EXPECT_DOUBLE_EQ(r.ret, nom.ret);
  // Snapshot k restores state k.
  std::vector<double> x(2);
  env->Restore(nom.snapshots[57]);
  env->GetState(x);
  EXPECT_EQ(x[0], nom.trajectory.states(57, 0));
  EXPECT_EQ(x[1], nom.trajectory.states(57, 1));
}

TEST(Nominal, UnsafeVictimIsReportedAfterTheDrawLimit) {
  const auto f = Make("pendulum", "zero");
  try {
    MakeNominal(*f.env, *f.policy, f.spec, 1, 5);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no safe nominal trajectory"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("in 5 draws"), std::string::npos);
  }
}

TEST(Box, RadiusFromEpsOrInitialSetAndErrors) {
  const auto env = MakeEnv("car-platoon-4");
  const PerturbationBox b = MakeBox(env->Spec(), {"x0", "x3"}, 0.05);
  EXPECT_EQ(b.dims, (std::vector<int>{0, 3}));
  EXPECT_DOUBLE_EQ(b.radius[1], 0.05);
  const PerturbationBox i = MakeBoxFromInitialSet(env->Spec(), env->Spec().default_filter);
  EXPECT_EQ(i.Dim(), 7);
  EXPECT_DOUBLE_EQ(i.radius[4], 0.1);
  EXPECT_THROW(MakeBox(env->Spec(), {"x0"}, 0.0), InputError);
  EXPECT_THROW(MakeBox(env->Spec(), {"x0"}, -1.0), InputError);
  EXPECT_THROW(MakeBox(env->Spec(), {"x0"}, std::nan("")), InputError);
  EXPECT_THROW(MakeBox(env->Spec(), {"speed"}, 0.1), InputError);
  EXPECT_THROW(MakeBox(env->Spec(), {}, 0.1), InputError);
}

TEST(RandomAttack, EvaluationsMatchIndependentRolloutsAndThreadsAgree) {
  const auto f = Make("car-platoon-4", "lqr");
  const NominalTrajectory nom = MakeNominal(*f.env, *f.policy, f.spec, 3);
  // Large radius so that both outcomes occur.
  const PerturbationBox box = MakeBox(f.env->Spec(), f.env->Spec().default_filter, 0.4);
  AttackOptions o;
  o.seed = 5;
  o.threads = 1;
  const AttackSet a = RandomAttack(*f.env, *f.policy, f.spec, nom, box, 400, o);
  o.threads = 2;
  const AttackSet b = RandomAttack(*f.env, *f.policy, f.spec, nom, box, 400, o);
  ASSERT_EQ(a.evals.size(), 400u);
  const int64_t unsafe = a.UnsafeCount();
  EXPECT_GT(unsafe, 0);
  EXPECT_LT(unsafe, 400);
  for (size_t i = 0; i < a.evals.size(); ++i) {
    EXPECT_EQ(a.evals[i].k, b.evals[i].k);
    EXPECT_EQ(a.evals[i].delta, b.evals[i].delta);
    EXPECT_EQ(a.evals[i].robustness, b.evals[i].robustness);
  }
  EXPECT_EQ(a.unsafe_states, b.unsafe_states);
  // Each evaluation agrees with a rollout started by SetState from the stored perturbed
  // state (a different code path from Restore + Perturb).
  auto env = f.env->Clone();
  RolloutWorkspace work(env->Spec());
  for (size_t i = 0; i < 60; ++i) {
    const auto& e = a.evals[i];
    ASSERT_GE(e.k, 0);
    ASSERT_LT(e.k, 1000);
    for (double d : e.delta) ASSERT_LE(std::abs(d), 0.4);
    std::vector<double> s(a.perturbed_states.row(static_cast<Eigen::Index>(i)).data(),
                          a.perturbed_states.row(static_cast<Eigen::Index>(i)).data() + 7);
    for (int j = 0; j < 7; ++j) EXPECT_DOUBLE_EQ(s[j], nom.trajectory.states(e.k, j) + e.delta[j]);
    env->SetState(s);
    RolloutOptions ro;
    ro.steps = 1000 - e.k;
    ro.stop_at_violation = true;
    ActContext ctx;
    const EpisodeResult r = RunEpisode(*env, *f.policy, f.spec, ro, ctx, work);
    EXPECT_DOUBLE_EQ(r.min_robustness, e.robustness);
    EXPECT_EQ(r.safe, !e.unsafe);
  }
  // Unsafe rollouts start at the perturbed state and end at the first violation.
  ASSERT_EQ(a.unsafe_eval.size(), static_cast<size_t>(unsafe));
  for (size_t r = 0; r < a.unsafe_eval.size(); ++r) {
    const int64_t i = a.unsafe_eval[r];
    const int64_t first = a.unsafe_offsets[r], last = a.unsafe_offsets[r + 1] - 1;
    EXPECT_EQ(a.unsafe_states.row(first), a.perturbed_states.row(i));
    EXPECT_EQ(last - first, a.evals[static_cast<size_t>(i)].first_violation);
  }
}

TEST(AttackSetIo, RoundTripsAndRejectsOtherFiles) {
  const auto f = Make("pendulum", "lqr");
  const NominalTrajectory nom = MakeNominal(*f.env, *f.policy, f.spec, 1);
  const PerturbationBox box = MakeBoxFromInitialSet(f.env->Spec(), f.env->Spec().default_filter);
  AttackOptions o;
  o.seed = 2;
  const AttackSet a = RandomAttack(*f.env, *f.policy, f.spec, nom, box, 300, o);
  const std::string dir = ::testing::TempDir() + "/attackset_io";
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/a.h5";
  SaveAttackSet(a, path);
  const AttackSet b = LoadAttackSet(path);
  EXPECT_EQ(b.method, "random");
  EXPECT_EQ(b.box.names, a.box.names);
  EXPECT_EQ(b.box.radius, a.box.radius);
  ASSERT_EQ(b.evals.size(), a.evals.size());
  for (size_t i = 0; i < a.evals.size(); ++i) {
    EXPECT_EQ(b.evals[i].k, a.evals[i].k);
    EXPECT_EQ(b.evals[i].delta, a.evals[i].delta);
    EXPECT_EQ(b.evals[i].robustness, a.evals[i].robustness);
    EXPECT_EQ(b.evals[i].unsafe, a.evals[i].unsafe);
  }
  EXPECT_EQ(b.perturbed_states, a.perturbed_states);
  EXPECT_EQ(b.unsafe_states, a.unsafe_states);
  EXPECT_EQ(b.unsafe_offsets, a.unsafe_offsets);
  EXPECT_EQ(b.nominal.trajectory.states, a.nominal.trajectory.states);
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp-" + std::to_string(getpid())));
  // Not an attack set.
  const std::string junk = dir + "/junk.h5";
  {
    FILE* fp = fopen(junk.c_str(), "w");
    fputs("not hdf5", fp);
    fclose(fp);
  }
  EXPECT_THROW(LoadAttackSet(junk), InputError);
  EXPECT_THROW(LoadAttackSet(dir + "/missing.h5"), InputError);
}

TEST(EpsSearch, StopsAtTheFirstEpsWhereEveryVictimFails) {
  const auto f = Make("car-platoon-4", "lqr");
  const auto zero = ResolvePolicy("zero", *f.env);
  EpsSearchOptions o;
  o.start = 0.2;
  o.step = 0.02;
  o.max_eps = 0.6;
  o.trials = 100;
  o.seed = 4;
  o.threads = 2;
  const EpsSearchResult r = EpsSearch(*f.env, {f.policy.get(), zero.get()}, f.spec, f.env->Spec().default_filter, o);
  ASSERT_TRUE(r.found);
  ASSERT_GE(r.eps_tried.size(), 2u);
  EXPECT_DOUBLE_EQ(r.eps, r.eps_tried.back());
  EXPECT_GT(r.unsafe.back()[0], 0);
  EXPECT_GT(r.unsafe.back()[1], 0);
  EXPECT_EQ(r.unsafe[r.unsafe.size() - 2][0], 0);  // the LQR victim was safe one step earlier
  // Same answer with one thread.
  o.threads = 1;
  const EpsSearchResult s = EpsSearch(*f.env, {f.policy.get(), zero.get()}, f.spec, f.env->Spec().default_filter, o);
  EXPECT_EQ(s.unsafe, r.unsafe);
  o.step = 0.0;
  EXPECT_THROW(EpsSearch(*f.env, {f.policy.get()}, f.spec, f.env->Spec().default_filter, o), InputError);
}

}  // namespace
}  // namespace advshield

namespace advshield {
namespace {

TEST(FeatureSelection, RanksTheDimThatBreaksSafetyFirst) {
  // Platoon with LQR and radius 0.4 on every dim: only the relative speed x2 (safe bound
  // 0.35 < 0.4) can leave the safe set at once, so it must rank first and be kept.
  auto env = MakeEnv("car-platoon-4");
  const auto policy = ResolvePolicy("lqr", *env);
  const Spec spec = Spec::Parse(env->Spec().default_spec, env->Spec().variables);
  const NominalTrajectory nom = MakeNominal(*env, *policy, spec, 3);
  AttackRequest r;
  r.method = "random";
  r.box = MakeBox(env->Spec(), env->Spec().default_filter, 0.4);
  r.samples = 3000;
  r.features = "top-k:1";
  r.options.seed = 8;
  r.options.threads = 2;
  r.forest.n_trees = 30;
  const AttackRun run = RunAttack(*env, *policy, spec, nom, r);
  ASSERT_TRUE(run.stage1.has_value());
  EXPECT_GT(run.stage1->UnsafeCount(), 0);
  Eigen::Index best;
  run.importance.maxCoeff(&best);
  EXPECT_EQ(best, 2);
  EXPECT_EQ(run.set.box.names, (Names{"x2"}));
  EXPECT_NEAR(run.importance.sum(), 1.0, 1e-9);
  // Most unsafe perturbations need x2: attacking it alone keeps at least half the rate.
  EXPECT_GE(run.set.UnsafeCount() * 2, run.stage1->UnsafeCount());
  r.features = "top-k:9";
  EXPECT_THROW(RunAttack(*env, *policy, spec, nom, r), InputError);
  r.features = "best-three";
  EXPECT_THROW(RunAttack(*env, *policy, spec, nom, r), InputError);
}

}  // namespace
}  // namespace advshield

namespace advshield {
namespace {

TEST(BoAttack, EvaluatesEveryStrideStateDeterministicallyAndBeatsItsRandomStart) {
  auto env = MakeEnv("pendulum");
  const auto policy = ResolvePolicy("0.35*lqr", *env);
  const Spec spec = Spec::Parse(env->Spec().default_spec, env->Spec().variables);
  const NominalTrajectory nom = MakeNominal(*env, *policy, spec, 2);
  const PerturbationBox box = MakeBox(env->Spec(), env->Spec().default_filter, 0.1);
  for (const std::string method : {"gp-ei", "turbo"}) {
    bo::BoOptions bo;
    bo.method = method;
    bo.n_calls = 14;
    bo.n_initial = 5;
    bo.n_candidates = 500;
    AttackOptions o;
    o.seed = 9;
    o.threads = 1;
    const AttackSet a = BoAttack(*env, *policy, spec, nom, box, 40, bo, o);
    o.threads = 2;
    const AttackSet b = BoAttack(*env, *policy, spec, nom, box, 40, bo, o);
    ASSERT_EQ(a.evals.size(), 5u * 14u);  // k = 0, 40, 80, 120, 160
    for (size_t i = 0; i < a.evals.size(); ++i) {
      EXPECT_EQ(a.evals[i].k, static_cast<int>(i / 14) * 40);
      EXPECT_EQ(a.evals[i].delta, b.evals[i].delta) << method;
      EXPECT_EQ(a.evals[i].robustness, b.evals[i].robustness) << method;
      for (double d : a.evals[i].delta) EXPECT_LE(std::abs(d), 0.1);
    }
    EXPECT_EQ(a.perturbed_states, b.perturbed_states);
    // The guided calls reach at least as low a robustness as the random initial points, and
    // strictly lower on most attacked states.
    int better = 0;
    for (int g = 0; g < 5; ++g) {
      double init = INFINITY, guided = INFINITY;
      for (int c = 0; c < 14; ++c) {
        const double r = a.evals[static_cast<size_t>(g * 14 + c)].robustness;
        (c < 5 ? init : guided) = std::min(c < 5 ? init : guided, r);
      }
      better += guided < init ? 1 : 0;
    }
    EXPECT_GE(better, 4) << method;
    EXPECT_EQ(a.settings["n_calls"], 14);
    EXPECT_EQ(a.settings.value("method", "gp-ei"), method) << a.settings.dump();
  }
}

}  // namespace
}  // namespace advshield

namespace advshield {
namespace {

// The schema in docs/attackset.md is readable with h5py alone.
TEST(AttackSetIo, PythonReaderOfTheDocumentedSchemaAgrees) {
  if (std::system("/usr/bin/python3 -c 'import h5py, numpy' >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "python3-h5py/numpy not installed (scripts/setup.sh installs them)";
  }
  const auto f = Make("car-platoon-4", "lqr");
  const NominalTrajectory nom = MakeNominal(*f.env, *f.policy, f.spec, 3);
  AttackOptions o;
  o.seed = 5;
  const AttackSet a = RandomAttack(*f.env, *f.policy, f.spec, nom, MakeBox(f.env->Spec(), {"x2", "x4"}, 0.4), 500, o);
  ASSERT_GT(a.UnsafeCount(), 0);
  const std::string dir = ::testing::TempDir() + "/attackset_py";
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/a.h5";
  SaveAttackSet(a, path);
  const std::string script = dir + "/read.py";
  {
    FILE* fp = fopen(script.c_str(), "w");
    fputs(
        "import h5py, json, sys\n"
        "f = h5py.File(sys.argv[1], 'r')\n"
        "assert f.attrs['format'] == 'advshield.attackset' or f.attrs['format'] == b'advshield.attackset'\n"
        "unsafe = f['evals/unsafe'][:].astype(bool)\n"
        "off = f['unsafe_rollouts/offsets'][:].astype(int)\n"
        "idx = f['unsafe_rollouts/eval_index'][:]\n"
        "first = f['unsafe_rollouts/states'][off[0]:off[1]]\n"
        "same = bool((first[0] == f['evals/perturbed_state'][idx[0]]).all())\n"
        "print(int(unsafe.sum()), unsafe.size, len(idx), json.loads(f.attrs['filter'])[1], same)\n",
        fp);
    fclose(fp);
  }
  const std::string cmd = "/usr/bin/python3 " + script + " " + path;
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  char buf[256] = {0};
  const size_t n = fread(buf, 1, sizeof(buf) - 1, p);
  ASSERT_EQ(pclose(p), 0) << buf;
  const std::string expect = std::to_string(a.UnsafeCount()) + " 500 " + std::to_string(a.UnsafeCount()) + " x4 True\n";
  EXPECT_EQ(std::string(buf, n), expect);
}

TEST(Nominal, ReplaysFromAFileAndRejectsAnotherPolicy) {
  const auto f = Make("pendulum", "0.35*lqr");
  AttackSet set;
  set.method = "nominal";
  set.env = "pendulum";
  set.policy = f.policy->Describe();
  set.spec = f.spec.Text();
  set.box = MakeBox(f.env->Spec(), f.env->Spec().default_filter, 0.08);
  set.options.seed = 4;
  set.nominal = MakeNominal(*f.env, *f.policy, f.spec, 4);
  const std::string path = (std::filesystem::temp_directory_path() / "advshield_nominal_only.h5").string();
  SaveAttackSet(set, path);  // no evaluations: the nominal stage of the pipeline
  const AttackSet back = LoadAttackSet(path);
  EXPECT_TRUE(back.evals.empty());
  const NominalTrajectory nom = ReplayNominal(*f.env, *f.policy, f.spec, back);
  ASSERT_EQ(nom.snapshots.size(), set.nominal.snapshots.size());
  for (size_t t = 0; t < nom.snapshots.size(); ++t) EXPECT_EQ(nom.snapshots[t].data, set.nominal.snapshots[t].data);
  EXPECT_EQ(nom.ret, set.nominal.ret);
  const auto other = ResolvePolicy("lqr", *f.env);
  EXPECT_THROW(ReplayNominal(*f.env, *other, f.spec, back), InputError);
  AttackSet reseeded = back;
  reseeded.options.seed = 5;
  EXPECT_THROW(ReplayNominal(*f.env, *f.policy, f.spec, reseeded), InputError);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace advshield
