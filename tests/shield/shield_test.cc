// The shield, the auxiliary training env and the defense metrics, with a detector whose
// margin is a known function of the observation (so every expected count is computable).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "../counting_batch_policy.h"
#include "../temp_dir.h"
#include "advshield/core/error.h"
#include "advshield/envs/registry.h"
#include "advshield/eval/evaluate.h"
#include "advshield/io/files.h"
#include "advshield/shield/aux_env.h"
#include "advshield/shield/shield_policy.h"

namespace advshield {
namespace {

/// Fires when |o_0| >= bound: margin = (bound - |o_0|) / bound clipped to [-1, 1].
class AngleDetector final : public Detector {
 public:
  explicit AngleDetector(double bound, int obs_dim) : bound_(bound), obs_dim_(obs_dim) {}
  std::string Kind() const override { return "test"; }
  int ObsDim() const override { return obs_dim_; }
  double Margin(std::span<const double> obs) const override {
    return std::clamp((bound_ - std::abs(obs[0])) / bound_, -1.0, 1.0);
  }
  std::string Describe() const override { return "angle detector"; }

 private:
  double bound_;
  int obs_dim_;
};

struct PendulumParts {
  std::unique_ptr<Env> env;
  std::shared_ptr<const Policy> victim, aux;
  std::shared_ptr<const Detector> detector;
  std::shared_ptr<const Spec> spec;
};

PendulumParts Pendulum(const std::string& victim = "0.35*lqr") {
  PendulumParts s;
  s.env = MakeEnv("pendulum");
  s.victim = ResolvePolicy(victim, *s.env);
  s.aux = ResolvePolicy("lqr", *s.env);
  s.detector = std::make_shared<AngleDetector>(0.1, 2);
  s.spec = std::make_shared<Spec>(Spec::Parse(s.env->Spec().default_spec, s.env->Spec().variables));
  return s;
}

std::vector<double> Returns(const Env& env, const Policy& p, const Spec& spec, int n) {
  BatchOptions bo;
  bo.episodes = n;
  bo.seed = 5;
  std::vector<double> r;
  for (const auto& e : RunEpisodes(env, p, spec, bo)) r.push_back(e.ret);
  return r;
}

TEST(Shield, CountsInterventionsExactlyWhereTheDetectorFires) {
  const PendulumParts s = Pendulum("zero");
  const ShieldPolicy shield(s.victim, s.aux, s.detector, 0.0);
  auto env = s.env->Clone();
  env->Reset(3);
  RolloutOptions ro;
  ro.record = true;
  ActContext ctx;
  RolloutWorkspace work(env->Spec());
  const EpisodeResult r = RunEpisode(*env, shield, *s.spec, ro, ctx, work);
  const Trajectory& t = *r.trajectory;
  int64_t expected = 0;
  for (int i = 0; i < r.steps; ++i) {
    const bool fires = std::abs(t.obs(i, 0)) >= 0.1;
    expected += fires ? 1 : 0;
    if (!fires) {
      EXPECT_EQ(t.actions(i, 0), 0.0) << "victim (zero) acts when the detector is quiet, step " << i;
    }
  }
  EXPECT_EQ(r.interventions, expected);
  EXPECT_GT(expected, 0);
  EXPECT_LT(expected, r.steps);
}

TEST(Shield, ExtremeThresholdsReproduceVictimAndAuxExactly) {
  const PendulumParts s = Pendulum();
  const ShieldPolicy shield(s.victim, s.aux, s.detector, 0.0);
  // Margins are in [-1, 1]: C = 1 always fires (pure aux), C = -1.5 never (pure victim).
  EXPECT_EQ(Returns(*s.env, *shield.WithThreshold(1.0), *s.spec, 20), Returns(*s.env, *s.aux, *s.spec, 20));
  EXPECT_EQ(Returns(*s.env, *shield.WithThreshold(-1.5), *s.spec, 20), Returns(*s.env, *s.victim, *s.spec, 20));
}

// With a flight limit of 3 steps the fallback flies the first 3 steps of each unbroken run of
// firing steps and the victim the rest; a quiet step starts a new hand-over. Act, ActBatch and
// FallbackFlies agree, and asking twice at one step does not move the count.
TEST(Shield, AFlightLimitGivesTheVictimBackAfterThatManyStepsOfEachHandOver) {
  const PendulumParts s = Pendulum("zero");
  const ShieldPolicy shield(s.victim, s.aux, s.detector, 0.0, 3);
  EXPECT_EQ(shield.FlightSteps(), 3);
  EXPECT_EQ(shield.WithThreshold(0.5)->FlightSteps(), 3);
  // |o_0| = 0.2 fires, 0 does not: steps 0-6 fire, 7 is quiet, 8-11 fire again.
  const std::vector<double> angle = {0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0, 0.2, 0.2, 0.2, 0.2};
  const std::vector<bool> aux_flies = {true, true, true, false, false, false, false, false, true, true, true, false};
  ActContext one, batched;
  std::vector<double> action(1);
  Mat batch_actions;
  for (size_t t = 0; t < angle.size(); ++t) {
    const std::vector<double> obs = {angle[t], 0.0};
    one.step = batched.step = static_cast<int64_t>(t);
    EXPECT_EQ(shield.FallbackFlies(obs, one), aux_flies[t]) << "step " << t;
    EXPECT_EQ(shield.FallbackFlies(obs, one), aux_flies[t]) << "asked twice at step " << t;
    shield.Act(obs, action, one);
    EXPECT_EQ(action[0] != 0.0, aux_flies[t]) << "the victim (zero) or the LQR at step " << t;
    Mat o(2, 1);
    o << angle[t], 0.0;
    ActContext* contexts[] = {&batched};
    shield.ActBatch(o, batch_actions, contexts);
    EXPECT_EQ(batch_actions(0, 0), action[0]) << "step " << t;
  }
  EXPECT_EQ(one.interventions, 6);
  EXPECT_EQ(batched.interventions, 6);
  EXPECT_THROW(ShieldPolicy(s.victim, s.aux, s.detector, 0.0, -1), InputError);
}

TEST(Shield, RejectsMismatchedParts) {
  const PendulumParts s = Pendulum();
  auto platoon = MakeEnv("car-platoon-4");
  std::shared_ptr<const Policy> other = ResolvePolicy("lqr", *platoon);
  EXPECT_THROW(ShieldPolicy(s.victim, other, s.detector, 0.0), InputError);
  EXPECT_THROW(ShieldPolicy(s.victim, s.aux, std::make_shared<AngleDetector>(0.1, 7), 0.0), InputError);
  EXPECT_THROW(ShieldPolicy(s.victim, s.aux, s.detector, std::nan("")), InputError);
}

AttackSet WeakPendulumBoAttack(const PendulumParts& s, NominalTrajectory& nominal) {
  nominal = MakeNominal(*s.env, *s.victim, *s.spec, 1);
  const PerturbationBox box = MakeBox(s.env->Spec(), s.env->Spec().default_filter, 0.08);
  bo::BoOptions bo;
  bo.n_calls = 12;
  bo.n_initial = 6;
  bo.n_candidates = 500;
  AttackOptions ao;
  ao.seed = 1;
  ao.threads = 2;
  return BoAttack(*s.env, *s.victim, *s.spec, nominal, box, 4, bo, ao);
}

TEST(Defense, ReplayOfTheVictimIsAlwaysUnsafeAndTheAuxFixesWhatItFixes) {
  const PendulumParts s = Pendulum();
  NominalTrajectory nominal;
  const AttackSet set = WeakPendulumBoAttack(s, nominal);
  ASSERT_GT(set.UnsafeCount(), 0);
  const ReplayResult self = ReplayUnsafe(*s.env, *s.victim, *s.spec, nominal, set, 2);
  EXPECT_EQ(self.unsafe.count, set.UnsafeCount());
  EXPECT_EQ(self.safe.count, 0);
  EXPECT_EQ(self.interventions, 0);
  // The shield at C = 1 is the aux policy: same outcome as replaying the aux directly, and every
  // step is an intervention.
  const ShieldPolicy always(s.victim, s.aux, s.detector, 1.0);
  const ReplayResult a = ReplayUnsafe(*s.env, always, *s.spec, nominal, set, 1);
  const ReplayResult b = ReplayUnsafe(*s.env, *s.aux, *s.spec, nominal, set, 2);
  EXPECT_EQ(a.safe.count, b.safe.count);
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_EQ(a.interventions, a.steps);
  EXPECT_GT(b.safe.count, 0) << "full LQR should rescue some states the weak controller loses";
  EXPECT_EQ(a.safe.total, set.UnsafeCount());
}

TEST(Defense, ReplayOfASubsetEqualsThoseStatesOfTheFullReplay) {
  const PendulumParts s = Pendulum();
  NominalTrajectory nominal;
  const AttackSet set = WeakPendulumBoAttack(s, nominal);
  const ReplayResult full = ReplayUnsafe(*s.env, *s.aux, *s.spec, nominal, set, 2);
  ASSERT_GE(full.eval_index.size(), 3u);
  const std::vector<int64_t> only = {full.eval_index[0], full.eval_index[2]};
  const ReplayResult part = ReplayUnsafe(*s.env, *s.aux, *s.spec, nominal, set, 1, only);
  EXPECT_EQ(part.eval_index, only);
  EXPECT_EQ(part.safe.total, 2);
  EXPECT_EQ(part.stayed_safe[0], full.stayed_safe[0]);
  EXPECT_EQ(part.stayed_safe[1], full.stayed_safe[2]);
  int64_t safe_evals = -1;  // an evaluation that was safe is not an unsafe state to replay
  for (size_t i = 0; i < set.evals.size() && safe_evals < 0; ++i) {
    if (!set.evals[i].unsafe) safe_evals = static_cast<int64_t>(i);
  }
  if (safe_evals >= 0) {
    EXPECT_THROW(ReplayUnsafe(*s.env, *s.aux, *s.spec, nominal, set, 1, std::vector<int64_t>{safe_evals}), InputError);
  }
  EXPECT_THROW(ReplayUnsafe(*s.env, *s.aux, *s.spec, nominal, set, 1, std::vector<int64_t>{only[1], only[0]}),
               InputError);
}

// The lines of a text file.
std::vector<std::string> Lines(const std::string& path) {
  std::vector<std::string> lines;
  std::istringstream in(ReadFile(path));
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}

TEST(Defense, AJournalledEvaluationResumesBitForBitAfterAKill) {
  const PendulumParts s = Pendulum();
  NominalTrajectory nominal;
  const AttackSet set = WeakPendulumBoAttack(s, nominal);
  const PerturbationBox box = MakeBox(s.env->Spec(), s.env->Spec().default_filter, 0.08);
  const ReplayResult plain = ReplayUnsafe(*s.env, *s.aux, *s.spec, nominal, set, 2);
  const PerformanceResult plain_perf = EvaluatePerformance(*s.env, *s.aux, *s.spec, nominal, box, 40, 9, 2);
  const testing::ScopedTempDir dir("journal");
  const std::string path = dir.File("evaluate.journal");
  {
    EvalJournal j(path, "key-1");
    EXPECT_EQ(j.Loaded(), 0);
    const ReplayResult r = ReplayUnsafe(*s.env, *s.aux, *s.spec, nominal, set, 2, {}, nullptr, {&j, "defense"});
    EXPECT_EQ(r.stayed_safe, plain.stayed_safe);
    EXPECT_EQ(r.steps_each, plain.steps_each);
    const PerformanceResult p =
        EvaluatePerformance(*s.env, *s.aux, *s.spec, nominal, box, 40, 9, 1, nullptr, {&j, "performance"});
    EXPECT_EQ(p.returns, plain_perf.returns);
  }
  const std::vector<std::string> full = Lines(path);
  ASSERT_EQ(static_cast<int64_t>(full.size()), 1 + set.UnsafeCount() + 40);
  // A kill in the middle of writing record 3: two whole records and a cut third.
  {
    std::ofstream cut(path, std::ios::trunc);
    cut << full[0] << "\n" << full[1] << "\n" << full[2] << "\n" << full[3].substr(0, full[3].size() / 2);
  }
  {
    EvalJournal j(path, "key-1");
    EXPECT_EQ(j.Loaded(), 2);
    const ReplayResult r = ReplayUnsafe(*s.env, *s.aux, *s.spec, nominal, set, 1, {}, nullptr, {&j, "defense"});
    EXPECT_EQ(r.stayed_safe, plain.stayed_safe);
    EXPECT_EQ(r.interventions_each, plain.interventions_each);
    EXPECT_EQ(r.steps_each, plain.steps_each);
  }
  EXPECT_EQ(static_cast<int64_t>(Lines(path).size()), 1 + set.UnsafeCount()) << "the cut record is redone once";
  // The records are what a resumed run uses: flip one replay's outcome in the file.
  std::vector<std::string> lines = Lines(path);
  std::istringstream first(lines[1]);
  std::string part;
  int64_t index = -1;
  first >> part >> index;
  ASSERT_EQ(part, "defense");
  const size_t flipped = static_cast<size_t>(std::find(plain.eval_index.begin(), plain.eval_index.end(), index) -
                                             plain.eval_index.begin());
  ASSERT_LT(flipped, plain.eval_index.size());
  std::vector<std::string> fields;
  for (std::istringstream f(lines[1]); f;) {
    std::string w;
    if (f >> w) fields.push_back(w);
  }
  fields[3] = fields[3] == "1" ? "0" : "1";  // the unsafe flag
  lines[1] = fields[0];
  for (size_t i = 1; i < fields.size(); ++i) lines[1] += " " + fields[i];
  {
    std::ofstream out(path, std::ios::trunc);
    for (const std::string& l : lines) out << l << "\n";
  }
  {
    EvalJournal j(path, "key-1");
    const ReplayResult r = ReplayUnsafe(*s.env, *s.aux, *s.spec, nominal, set, 2, {}, nullptr, {&j, "defense"});
    EXPECT_NE(r.stayed_safe[flipped], plain.stayed_safe[flipped]);
  }
  // Another key (a changed config) starts afresh, and Remove deletes the file.
  {
    EvalJournal j(path, "key-2");
    EXPECT_EQ(j.Loaded(), 0);
    EXPECT_EQ(Lines(path).size(), 1u);
    j.Remove();
  }
  EXPECT_FALSE(std::filesystem::exists(path));
}

TEST(Defense, PerformanceIsPairedAndThreadIndependent) {
  const PendulumParts s = Pendulum();
  const NominalTrajectory nominal = MakeNominal(*s.env, *s.victim, *s.spec, 1);
  const PerturbationBox box = MakeBox(s.env->Spec(), s.env->Spec().default_filter, 0.08);
  const PerformanceResult p1 = EvaluatePerformance(*s.env, *s.victim, *s.spec, nominal, box, 200, 9, 1);
  const PerformanceResult p2 = EvaluatePerformance(*s.env, *s.victim, *s.spec, nominal, box, 200, 9, 2);
  EXPECT_EQ(p1.returns, p2.returns);
  EXPECT_EQ(p1.interventions.count, 0);
  // Pure-aux shield = the aux policy on the same starts.
  const ShieldPolicy always(s.victim, s.aux, s.detector, 1.0);
  const PerformanceResult ps = EvaluatePerformance(*s.env, always, *s.spec, nominal, box, 200, 9, 2);
  const PerformanceResult pa = EvaluatePerformance(*s.env, *s.aux, *s.spec, nominal, box, 200, 9, 2);
  EXPECT_EQ(ps.returns, pa.returns);
  EXPECT_EQ(ps.interventions.count, ps.interventions.total);
  double mean = 0.0;
  for (double r : p1.returns) mean += r / 200.0;
  EXPECT_NEAR(p1.ret.mean, mean, 1e-9 * std::abs(mean));
  EXPECT_DOUBLE_EQ(RelativeChange(-100.0, -105.0), -0.05);
  EXPECT_DOUBLE_EQ(RelativeChange(100.0, 105.0), 0.05);
  EXPECT_DOUBLE_EQ(AttackImprovement(40, 3), 1.0 - 3.0 / 40.0);
  EXPECT_DOUBLE_EQ(AttackImprovement(0, 0), 0.0);
}

TEST(Defense, AShieldAroundABatchingVictimEvaluatesInLockstepWithTheSameResults) {
  // The victim batches across episodes (as a batched Python callable does): the replays and
  // performance episodes of a shield around it are stepped together, the victim called once per
  // step from this thread for the episodes the detector leaves to it, and every outcome,
  // including each episode's interventions, equals the one-episode-at-a-time evaluation's.
  const PendulumParts s = Pendulum();
  NominalTrajectory nominal;
  const AttackSet set = WeakPendulumBoAttack(s, nominal);
  ASSERT_GT(set.UnsafeCount(), 1);
  const ShieldPolicy plain(s.victim, s.aux, s.detector, 0.0);
  const ReplayResult want = ReplayUnsafe(*s.env, plain, *s.spec, nominal, set, 2);
  const PerformanceResult want_perf = EvaluatePerformance(*s.env, plain, *s.spec, nominal, set.box, 150, 9, 2);
  ASSERT_GT(want.interventions, 0);
  ASSERT_LT(want.interventions, want.steps);  // both sides act
  for (const int threads : {1, 2}) {
    const auto victim = std::make_shared<testing::CountingBatchPolicy>(*s.victim, true);
    const ShieldPolicy batched(victim, s.aux, s.detector, 0.0);
    ASSERT_TRUE(batched.BatchesAcrossEpisodes());
    const ReplayResult got = ReplayUnsafe(*s.env, batched, *s.spec, nominal, set, threads);
    EXPECT_EQ(got.eval_index, want.eval_index);
    EXPECT_EQ(got.stayed_safe, want.stayed_safe);
    EXPECT_EQ(got.interventions_each, want.interventions_each);
    EXPECT_EQ(got.steps_each, want.steps_each);
    const PerformanceResult perf = EvaluatePerformance(*s.env, batched, *s.spec, nominal, set.box, 150, 9, threads);
    EXPECT_EQ(perf.returns, want_perf.returns);
    EXPECT_EQ(perf.interventions.count, want_perf.interventions.count);
    EXPECT_EQ(perf.safe.count, want_perf.safe.count);
    EXPECT_EQ(victim->single_calls, 0);
    EXPECT_GT(victim->widest, 1);
    EXPECT_FALSE(victim->called_off_thread);
  }
  // Journalled in lockstep: a replay cut after two records resumes with the same outcomes and
  // redoes only the rest.
  const auto victim = std::make_shared<testing::CountingBatchPolicy>(*s.victim, true);
  const ShieldPolicy batched(victim, s.aux, s.detector, 0.0);
  const testing::ScopedTempDir dir("lockstep-journal");
  const std::string path = dir.File("evaluate.journal");
  {
    EvalJournal j(path, "key");
    EXPECT_EQ(ReplayUnsafe(*s.env, batched, *s.spec, nominal, set, 2, {}, nullptr, {&j, "defense"}).stayed_safe,
              want.stayed_safe);
  }
  const std::vector<std::string> full = Lines(path);
  ASSERT_EQ(static_cast<int64_t>(full.size()), 1 + set.UnsafeCount());
  {
    std::ofstream cut(path, std::ios::trunc);
    cut << full[0] << "\n" << full[1] << "\n" << full[2] << "\n";
  }
  EvalJournal j(path, "key");
  EXPECT_EQ(j.Loaded(), 2);
  const ReplayResult resumed = ReplayUnsafe(*s.env, batched, *s.spec, nominal, set, 2, {}, nullptr, {&j, "defense"});
  EXPECT_EQ(resumed.stayed_safe, want.stayed_safe);
  EXPECT_EQ(resumed.interventions_each, want.interventions_each);
  EXPECT_EQ(static_cast<int64_t>(Lines(path).size()), 1 + set.UnsafeCount());
}

TEST(Defense, SweepValuesAreEquallySpacedAndEndpointsIncluded) {
  const auto cs = SweepValues(-0.5, 0.4, 10);
  ASSERT_EQ(cs.size(), 10u);
  EXPECT_DOUBLE_EQ(cs.front(), -0.5);
  EXPECT_DOUBLE_EQ(cs.back(), 0.4);
  EXPECT_NEAR(cs[1] - cs[0], 0.1, 1e-15);
  EXPECT_THROW(SweepValues(1.0, 0.0, 10), InputError);
  EXPECT_THROW(SweepValues(0.0, 1.0, 1), InputError);
}

TEST(AuxEnv, RewardIsDetectorPlusRobustnessAndEpisodesEndWhenUnsafe) {
  const PendulumParts s = Pendulum();
  AuxRewardOptions o;
  o.w_det = 2.0;
  o.w_safe = 3.0;
  o.attack_start_fraction = 0.0;
  auto aux = MakeAuxTrainingEnv(*s.env, s.detector, s.spec, nullptr, o);
  aux->Reset(7);
  auto ref = s.env->Clone();
  ref->Reset(StreamSeed(7, 1));
  std::vector<double> a(2), b(2), obs(2), vars(static_cast<size_t>(ref->Spec().NumVars()));
  aux->GetState(a);
  ref->GetState(b);
  EXPECT_EQ(a, b) << "a nominal start is the inner env's reset";
  const std::vector<double> action = {3.0};
  const StepResult r = aux->Step(action);
  ref->Step(action);
  ref->Observe(obs);
  ref->Variables(vars);
  const double l = s.spec->Robustness(vars);
  const double det = s.detector->Fires(obs, 0.0) ? 0.0 : 1.0;
  EXPECT_DOUBLE_EQ(r.reward, 2.0 * det + 3.0 * l);
  EXPECT_FALSE(r.terminated);
  // Put the pendulum outside the safe set: the next step ends the episode.
  const std::vector<double> bad = {0.6, 0.0};
  aux->SetState(bad);
  const StepResult r2 = aux->Step(action);
  EXPECT_TRUE(r2.terminated);
  EXPECT_LT(r2.reward, 0.0);
}

TEST(AuxEnv, StartsFromAttackStatesWithTheRequestedFrequency) {
  const PendulumParts s = Pendulum();
  auto starts = std::make_shared<RowMat>(3, 2);
  *starts << 0.3, 0.1, -0.3, 0.2, 0.25, -0.25;
  AuxRewardOptions o;
  o.attack_start_fraction = 0.5;
  auto aux = MakeAuxTrainingEnv(*s.env, s.detector, s.spec, starts, o);
  int from_pool = 0;
  std::vector<double> x(2);
  const int n = 2000;
  for (int i = 0; i < n; ++i) {
    aux->Reset(static_cast<uint64_t>(i));
    aux->GetState(x);
    for (int r = 0; r < 3; ++r) from_pool += (x[0] == (*starts)(r, 0) && x[1] == (*starts)(r, 1)) ? 1 : 0;
  }
  EXPECT_NEAR(static_cast<double>(from_pool) / n, 0.5, 0.04);  // 4.5 sigma of a binomial(2000, 0.5)
  auto wrong = std::make_shared<RowMat>(2, 7);
  wrong->setZero();
  EXPECT_THROW(MakeAuxTrainingEnv(*s.env, s.detector, s.spec, wrong, o), InputError);
  o.attack_start_fraction = 1.5;
  EXPECT_THROW(MakeAuxTrainingEnv(*s.env, s.detector, s.spec, starts, o), InputError);
}

TEST(AuxEnv, StartStatesAreUnsafeRolloutsWithoutTheirViolatingState) {
  AttackSet set;
  set.unsafe_eval = {0, 4};
  set.unsafe_offsets = {0, 3, 4};
  set.unsafe_states.resize(4, 2);
  set.unsafe_states << 1, 1, 2, 2, 3, 3, 4, 4;
  const RowMat starts = AuxStartStates(set);
  ASSERT_EQ(starts.rows(), 3);
  EXPECT_EQ(starts(0, 0), 1);
  EXPECT_EQ(starts(1, 0), 2);
  EXPECT_EQ(starts(2, 0), 4) << "a rollout unsafe at its start keeps that start";
  const RowMat exact = AuxStartStates(set, true);  // the perturbed states only
  ASSERT_EQ(exact.rows(), 2);
  EXPECT_EQ(exact(0, 0), 1);
  EXPECT_EQ(exact(1, 0), 4);
}

}  // namespace
}  // namespace advshield
