#include "advshield/fallback/plan_library.h"

#include <gtest/gtest.h>

#include "../env_fixture.h"
#include "../temp_dir.h"
#include "advshield/attack/attack.h"
#include "advshield/ceiling/offset_search.h"
#include "advshield/core/error.h"
#include "advshield/fallback/mpc_policy.h"
#include "advshield/rollout/rollout.h"
#include "advshield/shield/detector.h"

namespace advshield {
namespace {

// The pendulum from (0.4, 0.4) rad, rad/s: 0.3 x the LQR gain loses it within 60 steps; a
// plan of 4 offsets over 60 steps on top of it holds it.
struct WeakPendulum {
  testing::EnvFixture f = testing::MakeEnvFixture("pendulum", "lqr");
  std::shared_ptr<const Policy> weak = ResolvePolicy("0.3*lqr", *f.env);
  std::vector<double> start = {0.4, 0.4};
  // The library of one plan: the search's certificate from `start`, and its actions.
  PlanLibrary library;
  RowMat certificate;
  WeakPendulum() {
    auto env = f.env->Clone();
    env->SetState(start);
    SimState s;
    env->Save(s);
    SamplingOptions o;
    o.samples = 16;
    o.iterations = 4;
    o.knots = 4;
    o.plan_steps = 60;
    OffsetSearch search(*f.env, f.spec, {weak.get()}, o);
    const OffsetSearch::Outcome& out = search.Run(s, 60, 1, 2, 0.05, 0.05);
    EXPECT_TRUE(out.stopped);
    certificate = out.actions;
    std::vector<double> obs(2);
    env->Observe(obs);
    library.keys.resize(1, 2);
    library.keys << obs[0], obs[1];
    library.plans = {out.offsets};
  }
  RolloutOptions Window() const {
    RolloutOptions r;
    r.steps = 60;
    return r;
  }
};

// The first actions of `fallback` and of the weak victim from pendulum state `state`.
std::pair<double, double> FirstActions(const Policy& fallback, const WeakPendulum& p, std::vector<double> state) {
  auto env = p.f.env->Clone();
  env->SetState(state);
  std::vector<double> obs(2), action(1), victim(1);
  env->Observe(obs);
  ActContext ctx, plain;
  ctx.plant = env.get();
  ctx.step = 0;
  fallback.Act(obs, action, ctx);
  p.weak->Act(obs, victim, plain);
  return {action[0], victim[0]};
}

// Flies `fallback` from the weak pendulum's start for 60 steps: its actions must be the
// certificate's, step for step.
void ExpectFliesTheCertificate(const Policy& fallback, const WeakPendulum& p) {
  auto env = p.f.env->Clone();
  env->SetState(p.start);
  std::vector<double> obs(2), action(1);
  ActContext ctx;
  ctx.plant = env.get();
  for (int t = 0; t < 60; ++t) {
    env->Observe(obs);
    ctx.step = t;
    fallback.Act(obs, action, ctx);
    ASSERT_EQ(action[0], p.certificate(t, 0)) << "step " << t;
    env->Step(action);
  }
}

TEST(PlanLibrary, FliesTheStoredPlanFromItsOwnStateAndGetsItsCertificate) {
  WeakPendulum p;
  PlanLibraryOptions o;
  o.lookahead = 60;
  const auto fallback = MakePlanLibraryPolicy(*p.f.env, p.f.spec, p.weak, p.library, o);
  auto env = p.f.env->Clone();
  RolloutWorkspace work(env->Spec());
  ActContext weak_ctx;
  env->SetState(p.start);
  ASSERT_FALSE(RunEpisode(*env, *p.weak, p.f.spec, p.Window(), weak_ctx, work).safe);
  // The victim alone fails its look-ahead, the stored plan holds: the episode is the
  // certificate, action for action.
  ExpectFliesTheCertificate(*fallback, p);
}

// A library whose one plan is useless (no offsets: the weak victim itself) loses the state;
// with a search where no plan holds, the fallback finds a plan from the plant's state and
// keeps it safe. Where a stored plan holds, the search never runs (the certificate is flown).
TEST(PlanLibrary, ASearchWhereNoStoredPlanHoldsSavesTheState) {
  WeakPendulum p;
  PlanLibrary useless = p.library;
  useless.plans[0].setZero();
  PlanLibraryOptions o;
  o.lookahead = 60;
  const auto window_safe = [&](const Policy& fallback) {
    auto env = p.f.env->Clone();
    RolloutWorkspace work(env->Spec());
    ActContext ctx;
    env->SetState(p.start);
    return RunEpisode(*env, fallback, p.f.spec, p.Window(), ctx, work).safe;
  };
  EXPECT_FALSE(window_safe(*MakePlanLibraryPolicy(*p.f.env, p.f.spec, p.weak, useless, o)));
  o.search_samples = 16;
  o.search_iterations = 4;
  const auto searching = MakePlanLibraryPolicy(*p.f.env, p.f.spec, p.weak, useless, o);
  EXPECT_NE(searching->Describe().find("a search of 16 x 4 plans"), std::string::npos) << searching->Describe();
  EXPECT_TRUE(window_safe(*searching));
  // Started from the victim alone (as the ceiling's search), or from both, it saves it too.
  // Here the stored plan is the victim's zero offsets, so the starts differ only in their draws.
  for (const char* start : {"victim", "both"}) {
    PlanLibraryOptions from = o;
    from.search_start = start;
    from.search_iterations = 8;
    const auto other = MakePlanLibraryPolicy(*p.f.env, p.f.spec, p.weak, useless, from);
    EXPECT_NE(other->Describe().find("the victim)"), std::string::npos) << other->Describe();
    EXPECT_TRUE(window_safe(*other)) << start;
  }
  // An episode with fewer steps left than a plan has runs too: the look-ahead stops at the
  // episode's end, but never gets shorter than a plan.
  {
    auto env = p.f.env->Clone();
    RolloutWorkspace work(env->Spec());
    ActContext ctx;
    env->SetState(p.start);
    RolloutOptions two = p.Window();
    two.steps = 2;
    EXPECT_EQ(RunEpisode(*env, *searching, p.f.spec, two, ctx, work).steps, 2);
  }
  // With the good plan stored, the search changes nothing: the episode is the certificate.
  ExpectFliesTheCertificate(*MakePlanLibraryPolicy(*p.f.env, p.f.spec, p.weak, p.library, o), p);
  // A search needs a look-ahead to check its plans, and a budget that makes sense.
  PlanLibraryOptions bad = o;
  bad.lookahead = 0;
  bad.scorer = nullptr;
  EXPECT_THROW(MakePlanLibraryPolicy(*p.f.env, p.f.spec, p.weak, p.library, bad), InputError);
  bad = o;
  bad.search_iterations = 0;
  EXPECT_THROW(MakePlanLibraryPolicy(*p.f.env, p.f.spec, p.weak, p.library, bad), InputError);
  bad = o;
  bad.search_start = "nearest";
  EXPECT_THROW(MakePlanLibraryPolicy(*p.f.env, p.f.spec, p.weak, p.library, bad), InputError);
}

// Re-planning at every step, the action at each state of a flight is the one a library with no
// plan in flight takes there: the first step of a fresh choice from that state. It starts as
// the certificate and then departs from it, which flies each knot of its plan in turn.
TEST(PlanLibrary, ReplanningAtEveryStepActsAsAFreshChoiceAtEachState) {
  WeakPendulum p;
  PlanLibraryOptions o;
  o.lookahead = 60;
  const auto holding = MakePlanLibraryPolicy(*p.f.env, p.f.spec, p.weak, p.library, o);
  o.replan_every_step = true;
  const auto replanning = MakePlanLibraryPolicy(*p.f.env, p.f.spec, p.weak, p.library, o);
  EXPECT_NE(replanning->Describe().find("at every step"), std::string::npos) << replanning->Describe();
  auto env = p.f.env->Clone();
  env->SetState(p.start);
  std::vector<double> obs(2), state(2), action(1);
  ActContext ctx;
  ctx.plant = env.get();
  int departs = 0;
  for (int t = 0; t < 60; ++t) {
    env->Observe(obs);
    env->GetState(state);
    ctx.step = t;
    replanning->Act(obs, action, ctx);
    ASSERT_EQ(action[0], FirstActions(*holding, p, state).first) << "step " << t;
    if (t == 0) {
      EXPECT_EQ(action[0], p.certificate(0, 0));
    }
    departs += action[0] != p.certificate(t, 0) ? 1 : 0;
    env->Step(action);
  }
  EXPECT_GT(departs, 0);
}

// Of two stored plans at the same key that both hold, the first in the order (ties by index)
// is flown by default; with pick_smallest the one with the smaller offsets, though it comes
// second.
TEST(PlanLibrary, PickingTheSmallestFliesTheSmallerOfTwoHoldingPlans) {
  WeakPendulum p;
  PlanLibraryOptions o;
  o.lookahead = 60;
  PlanLibrary larger = p.library;
  larger.plans[0] *= 1.1;
  PlanLibrary two = p.library;
  two.keys = RowMat(2, 2);
  two.keys.row(0) = p.library.keys.row(0);
  two.keys.row(1) = p.library.keys.row(0);
  two.plans = {larger.plans[0], p.library.plans[0]};
  // The larger plan holds on its own, and its first action is not the certificate's.
  auto env = p.f.env->Clone();
  RolloutWorkspace work(env->Spec());
  ActContext ctx;
  env->SetState(p.start);
  const auto larger_alone = MakePlanLibraryPolicy(*p.f.env, p.f.spec, p.weak, larger, o);
  ASSERT_TRUE(RunEpisode(*env, *larger_alone, p.f.spec, p.Window(), ctx, work).safe);
  const double larger_first = FirstActions(*larger_alone, p, p.start).first;
  ASSERT_NE(larger_first, p.certificate(0, 0));
  EXPECT_EQ(FirstActions(*MakePlanLibraryPolicy(*p.f.env, p.f.spec, p.weak, two, o), p, p.start).first, larger_first);
  o.pick_smallest = true;
  const auto smallest = MakePlanLibraryPolicy(*p.f.env, p.f.spec, p.weak, two, o);
  EXPECT_NE(smallest->Describe().find("smallest offsets"), std::string::npos) << smallest->Describe();
  ExpectFliesTheCertificate(*smallest, p);
  // Where the victim alone holds, it is still flown: it has no offsets at all.
  const auto [action, victim] = FirstActions(*smallest, p, {0.05, 0.0});
  EXPECT_EQ(action, victim);
}

TEST(PlanLibrary, KeepsTheVictimWhereItHoldsAndNeedsAPlant) {
  WeakPendulum p;
  const auto fallback = MakePlanLibraryPolicy(*p.f.env, p.f.spec, p.weak, p.library, PlanLibraryOptions{});
  const auto [action, victim] = FirstActions(*fallback, p, {0.05, 0.0});
  EXPECT_EQ(action, victim);
  std::vector<double> obs = {0.05, 0.0}, out(1);
  ActContext no_plant;
  EXPECT_THROW(fallback->Act(obs, out, no_plant), InputError);
}

TEST(PlanLibrary, SameEpisodesAtAnyThreadCount) {
  WeakPendulum p;
  const auto fallback = MakePlanLibraryPolicy(*p.f.env, p.f.spec, p.weak, p.library, PlanLibraryOptions{});
  BatchOptions b;
  b.episodes = 6;
  b.seed = 3;
  b.rollout.steps = 80;
  b.init_state = p.start;
  const auto one = RunEpisodes(*p.f.env, *fallback, p.f.spec, b);
  b.threads = 2;
  const auto two = RunEpisodes(*p.f.env, *fallback, p.f.spec, b);
  for (size_t i = 0; i < one.size(); ++i) {
    EXPECT_TRUE(one[i].safe);
    EXPECT_EQ(one[i].ret, two[i].ret);
    EXPECT_EQ(one[i].min_robustness, two[i].min_robustness);
  }
}

// A sampling ceiling (plans of 20 steps) of a platoon attack with a 100-step window.
struct PlatoonCeiling {
  testing::EnvFixture f = testing::MakeEnvFixture("car-platoon-4", "lqr");
  NominalTrajectory nominal = MakeNominal(*f.env, *f.policy, f.spec, 3);
  AttackSet set;
  CeilingResult c;
  PlatoonCeiling() {
    AttackOptions ao;
    ao.seed = 5;
    ao.horizon = 100;
    set = RandomAttack(*f.env, *f.policy, f.spec, nominal, MakeBox(f.env->Spec(), {"x1", "x2", "x4"}, 0.45), 400, ao);
    CeilingOptions co;
    co.method = "sampling";
    co.seed = 9;
    co.sampling.samples = 16;
    co.sampling.iterations = 3;
    co.sampling.plan_steps = 20;
    c = ComputeCeiling(*f.env, *f.policy, f.spec, nominal, set, co);
  }
};

// The states along the certificates: after the plan's 20 steps the certificate is the victim's
// own flight, so the victim alone holds from there for the rest of the window.
TEST(PlanLibrary, AfterAPlanTheVictimAloneHoldsOnTheCertifiedFlight) {
  const PlatoonCeiling p;
  const CeilingResult& c = p.c;
  int64_t certified = 0;
  for (const CeilingState& st : c.states) certified += st.label == RecoveryLabel::kRecoverable && st.plan_base == 0;
  ASSERT_GT(certified, 3);
  ASSERT_EQ(c.Count(RecoveryLabel::kRecoverable), certified) << "every certificate around the victim";
  RescueStates states = RescueStatesOfCeiling(c, "c.h5");
  const auto tested = static_cast<int64_t>(states.windows.size());
  AddFlightStates(c, *p.f.env, {20, 100, 0}, states);  // 100 and 0 are outside (0, window): skipped
  ASSERT_EQ(static_cast<int64_t>(states.windows.size()), tested + certified);
  RescueStates flight;
  flight.obs = states.obs.bottomRows(certified);
  flight.starts = states.starts.bottomRows(certified);
  flight.windows.assign(states.windows.begin() + tested, states.windows.end());
  flight.library_index.assign(states.library_index.begin() + tested, states.library_index.end());
  for (const int w : flight.windows) EXPECT_EQ(w, 80);
  const PlanLibrary lib = PlanLibraryOfCeiling(c, "c.h5");
  const PlanRescueData d = PlanRescuePairs(*p.f.env, p.f.spec, *p.f.policy, lib, flight, 2, 1, 1);
  EXPECT_EQ(d.victim_holds, certified);
}

// End to end: a sampling ceiling of a platoon attack, saved and named as the fallback, keeps
// every state it certified safe over its window (each state's own plan is in the library).
TEST(PlanLibrary, ACeilingFileAsTheFallbackKeepsEveryCertifiedStateSafe) {
  const PlatoonCeiling p;
  const auto& f = p.f;
  const CeilingResult& c = p.c;
  const AttackSet& set = p.set;
  ASSERT_GT(c.Count(RecoveryLabel::kRecoverable), 3);
  testing::ScopedTempDir dir("plan_library");
  SaveCeiling(c, dir.File("ceiling.h5"));
  MpcOptions o;
  o.horizon = 100;  // the attack's window
  o.samples = 4;
  const std::shared_ptr<const Policy> victim(f.policy.get(), [](const Policy*) {});
  const auto fallback = ResolveFallbackPolicy(dir.File("ceiling.h5"), *f.env, f.spec, o, victim);
  EXPECT_NE(fallback->Describe().find("plan library"), std::string::npos);
  auto env = f.env->Clone();
  RolloutWorkspace work(env->Spec());
  for (size_t s = 0; s < c.states.size(); ++s) {
    if (c.states[s].label != RecoveryLabel::kRecoverable) continue;
    const auto row = set.perturbed_states.row(c.states[s].eval_index);
    env->SetState(std::span<const double>(row.data(), static_cast<size_t>(row.size())));
    RolloutOptions r;
    r.steps = c.states[s].window;
    ActContext ctx;
    EXPECT_TRUE(RunEpisode(*env, *fallback, f.spec, r, ctx, work).safe) << "certified state " << s;
  }
}

// The library of WeakPendulum with a second stored plan identical to the first (key and plan).
PlanLibrary Twins(const WeakPendulum& p) {
  PlanLibrary lib = p.library;
  lib.keys.conservativeResize(2, Eigen::NoChange);
  lib.keys.row(1) = lib.keys.row(0);
  lib.plans.push_back(lib.plans[0]);
  return lib;
}

TEST(PlanLibrary, RescuePairsFlyEachStateWithTheOtherStatesPlans) {
  WeakPendulum p;
  const PlanLibrary lib = Twins(p);
  // Three states at the same start: the two stored ones and one that is not in the library.
  auto env = p.f.env->Clone();
  env->SetState(p.start);
  SimState s;
  env->Save(s);
  RescueStates states;
  states.obs.resize(3, 2);
  states.starts.resize(3, static_cast<Eigen::Index>(s.data.size()));
  for (int i = 0; i < 3; ++i) {
    states.obs.row(i) = lib.keys.row(0);
    states.starts.row(i) = Eigen::Map<const Eigen::RowVectorXd>(s.data.data(), states.starts.cols());
  }
  states.windows = {60, 60, 60};
  states.library_index = {0, 1, -1};
  const PlanRescueData d = PlanRescuePairs(*p.f.env, p.f.spec, *p.weak, lib, states, 4, 7, 1);
  // Candidates: the victim alone, then the stored plans but the state's own.
  ASSERT_EQ(d.pairs.Size(), 2 + 2 + 3);
  ASSERT_EQ(d.pairs.obs.cols(), PlanFeatureDim(lib));
  ASSERT_EQ(PlanFeatureDim(lib), 2 + 2 + 4);
  // The weak victim loses the state; each stored plan is the state's certificate.
  EXPECT_EQ(d.pairs.labels,
            (std::vector<int>{kPlanFails, kPlanHolds, kPlanFails, kPlanHolds, kPlanFails, kPlanHolds, kPlanHolds}));
  EXPECT_EQ(d.states, 3);
  EXPECT_EQ(d.rescued, 3);
  EXPECT_EQ(d.victim_holds, 0);
  EXPECT_EQ(d.first_holds, 3);
  // Features: the observation, key - observation, the offsets (zeros for the victim alone).
  for (int j = 0; j < 2; ++j) {
    EXPECT_EQ(d.pairs.obs(0, j), lib.keys(0, j));
    EXPECT_EQ(d.pairs.obs(0, 2 + j), 0.0);
    EXPECT_EQ(d.pairs.obs(1, 2 + j), 0.0);
  }
  for (int j = 0; j < 4; ++j) {
    EXPECT_EQ(d.pairs.obs(0, 4 + j), 0.0);
    EXPECT_EQ(d.pairs.obs(1, 4 + j), lib.plans[1][j]);
  }
  // The same pairs at any thread count.
  EXPECT_EQ(PlanRescuePairs(*p.f.env, p.f.spec, *p.weak, lib, states, 4, 7, 2).pairs.obs, d.pairs.obs);
  // A ceiling file without starts (from before they were stored) cannot be flown.
  CeilingResult old;
  old.method = "sampling";
  old.states.resize(2);
  old.obs = RowMat::Zero(2, 2);
  EXPECT_THROW(RescueStatesOfCeiling(old, "c.h5"), InputError);
}

// A linear scorer: P(holds) grows with `sign` x the first offset feature (the first knot's
// offset), so the candidate with the largest (sign +1) or smallest (-1) first offset comes first.
std::shared_ptr<const Detector> FirstOffsetScorer(const PlanLibrary& lib, float sign) {
  MlpPolicyData net;
  net.weights = {MatF::Zero(2, PlanFeatureDim(lib))};
  net.weights[0](1, 2 * lib.keys.cols()) = 100.0F * sign;
  net.biases = {VecF::Zero(2)};
  net.activations = {Activation::kIdentity};
  net.squash = OutputSquash::kNone;
  return MakeMlpDetector(net);
}

TEST(PlanLibrary, AScorerPicksTheCandidateWithoutLookAhead) {
  WeakPendulum p;
  PlanLibrary lib = Twins(p);
  lib.plans[0].setConstant(-0.5);  // two stored plans at the same key: -0.5 and +0.5 throughout
  lib.plans[1].setConstant(0.5);
  for (const float sign : {1.0F, -1.0F}) {
    PlanLibraryOptions o;
    o.lookahead = 0;
    o.scorer = FirstOffsetScorer(lib, sign);
    const auto fallback = MakePlanLibraryPolicy(*p.f.env, p.f.spec, p.weak, lib, o);
    EXPECT_NE(fallback->Describe().find("plan scorer"), std::string::npos);
    const auto [action, victim] = FirstActions(*fallback, p, p.start);
    EXPECT_DOUBLE_EQ(action, victim + 0.5 * sign) << "sign " << sign;
  }
  // Without look-ahead a scorer is needed, and it must read this library's features.
  PlanLibraryOptions none;
  none.lookahead = 0;
  EXPECT_THROW(MakePlanLibraryPolicy(*p.f.env, p.f.spec, p.weak, lib, none), InputError);
  PlanLibraryOptions other;
  other.scorer = FirstOffsetScorer(p.library, 1.0F);
  PlanLibrary wider = lib;
  for (Vec& plan : wider.plans) plan = Vec::Zero(8);
  wider.knots = 8;
  EXPECT_THROW(MakePlanLibraryPolicy(*p.f.env, p.f.spec, p.weak, wider, other), InputError);
}

TEST(PlanLibrary, BadLibrariesAndSettingsAreInputErrors) {
  WeakPendulum p;
  PlanLibraryOptions bad;
  bad.neighbours = 0;
  EXPECT_THROW(MakePlanLibraryPolicy(*p.f.env, p.f.spec, p.weak, p.library, bad), InputError);
  PlanLibrary short_plan = p.library;
  short_plan.plans[0].conservativeResize(3);
  EXPECT_THROW(MakePlanLibraryPolicy(*p.f.env, p.f.spec, p.weak, short_plan, PlanLibraryOptions{}), InputError);
  CeilingResult lp;
  lp.method = "lp";
  EXPECT_THROW(PlanLibraryOfCeiling(lp, "c.h5"), InputError);
  CeilingResult old;
  old.method = "sampling";
  old.states.resize(2);
  EXPECT_THROW(PlanLibraryOfCeiling(old, "c.h5"), InputError) << "no plans or observations";
}

}  // namespace
}  // namespace advshield
