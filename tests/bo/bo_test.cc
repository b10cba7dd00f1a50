#include "advshield/bo/bo.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "advshield/bo/test_functions.h"
#include "advshield/core/error.h"

namespace advshield::bo {
namespace {

Objective Wrap(const TestFunction& t) {
  return [&t](std::span<const double> x) { return t(x); };
}

TEST(Minimize, FindsTheBraninMinimumForMostSeeds) {
  const TestFunction branin = MakeTestFunction("branin");
  int hits = 0;
  for (uint64_t seed = 0; seed < 10; ++seed) {
    const BoResult r = Minimize(Wrap(branin), branin.low, branin.high, BoOptions{}, seed);
    ASSERT_EQ(r.evaluations.size(), 40u);
    ASSERT_GE(r.best, 0);
    const double best = r.evaluations[r.best].y;
    EXPECT_GE(best, branin.optimum - 1e-9);
    hits += best - branin.optimum < 1e-2 ? 1 : 0;
  }
  EXPECT_GE(hits, 7);
}

TEST(Minimize, IsDeterministicForASeedAndSharesInitialPointsWithRandomSearch) {
  const TestFunction h6 = MakeTestFunction("hartmann6");
  BoOptions o;
  o.n_calls = 14;
  o.n_candidates = 2000;
  const BoResult a = Minimize(Wrap(h6), h6.low, h6.high, o, 42);
  const BoResult b = Minimize(Wrap(h6), h6.low, h6.high, o, 42);
  const BoResult c = Minimize(Wrap(h6), h6.low, h6.high, o, 43);
  const BoResult rnd = MinimizeRandom(Wrap(h6), h6.low, h6.high, 14, 42);
  ASSERT_EQ(a.evaluations.size(), 14u);
  for (size_t i = 0; i < a.evaluations.size(); ++i) {
    EXPECT_EQ(a.evaluations[i].x, b.evaluations[i].x) << i;
    EXPECT_EQ(a.evaluations[i].y, b.evaluations[i].y) << i;
    EXPECT_EQ(a.evaluations[i].y, h6(std::span<const double>(a.evaluations[i].x.data(), 6)));
    EXPECT_TRUE((a.evaluations[i].x.array() >= h6.low.array()).all() &&
                (a.evaluations[i].x.array() <= h6.high.array()).all());
    if (i < 10) {
      EXPECT_EQ(a.evaluations[i].x, rnd.evaluations[i].x) << i;
    }
  }
  EXPECT_NE(a.evaluations[0].x, c.evaluations[0].x);
  EXPECT_NE(a.evaluations[12].x, rnd.evaluations[12].x);
  EXPECT_GT(a.likelihood_evaluations, 0);
  EXPECT_GT(a.acquisition_evaluations, 0);
  EXPECT_GT(a.cpu_seconds, 0.0);
}

TEST(Minimize, BestIndexIsTheMinimum) {
  const TestFunction branin = MakeTestFunction("branin");
  const BoResult r = MinimizeRandom(Wrap(branin), branin.low, branin.high, 50, 3);
  int best = 0;
  for (int i = 1; i < 50; ++i) best = r.evaluations[i].y < r.evaluations[best].y ? i : best;
  EXPECT_EQ(r.best, best);
}

TEST(Minimize, SurvivesNonFiniteObjectiveValues) {
  // A "diverging simulation": NaN on one half of the box, +inf on a strip, Branin elsewhere.
  const TestFunction branin = MakeTestFunction("branin");
  int calls = 0;
  auto f = [&](std::span<const double> x) {
    ++calls;
    if (x[0] > 5.0) return std::numeric_limits<double>::quiet_NaN();
    if (x[1] > 13.0) return std::numeric_limits<double>::infinity();
    if (x[1] < 0.5) return -std::numeric_limits<double>::infinity();
    return branin(x);
  };
  BoOptions o;
  o.n_calls = 25;
  o.n_candidates = 2000;
  const BoResult r = Minimize(f, branin.low, branin.high, o, 7);
  EXPECT_EQ(calls, 25);
  ASSERT_EQ(r.evaluations.size(), 25u);
  ASSERT_GE(r.best, 0);
  EXPECT_FALSE(std::isnan(r.evaluations[r.best].y));
  // All values non-finite: still runs to completion.
  const BoResult all_nan =
      Minimize([](std::span<const double>) { return std::nan(""); }, branin.low, branin.high, o, 7);
  EXPECT_EQ(all_nan.evaluations.size(), 25u);
}

TEST(Minimize, CallbackStopsEarly) {
  const TestFunction branin = MakeTestFunction("branin");
  int seen = 0;
  const BoResult r = Minimize(Wrap(branin), branin.low, branin.high, BoOptions{}, 1, [&](const Evaluation& e, int i) {
    EXPECT_EQ(i, seen);
    EXPECT_EQ(e.x.size(), 2);
    ++seen;
    return i < 11;
  });
  EXPECT_EQ(seen, 12);
  EXPECT_EQ(r.evaluations.size(), 12u);
}

TEST(Minimize, AvoidDuplicatesNeverRepeatsAPoint) {
  // A linear function: its minimum is the corner (0, 0), where plain EI (with the fitted noise,
  // sigma > 0 at evaluated points) re-proposes an evaluated point for this seed.
  auto f = [](std::span<const double> x) { return x[0] + x[1]; };
  auto count_duplicates = [](const BoResult& r) {
    int dups = 0;
    for (size_t i = 0; i < r.evaluations.size(); ++i) {
      for (size_t k = 0; k < i; ++k) dups += (r.evaluations[i].x - r.evaluations[k].x).cwiseAbs().maxCoeff() < 1e-3;
    }
    return dups;
  };
  BoOptions o;
  o.n_calls = 25;
  o.n_candidates = 1000;
  o.duplicate_tol = 1e-3;
  const Vec low = Vec::Zero(2), high = Vec::Ones(2);
  EXPECT_GE(count_duplicates(Minimize(f, low, high, o, 2)), 1);
  o.avoid_duplicates = true;
  EXPECT_EQ(count_duplicates(Minimize(f, low, high, o, 2)), 0);
}

TEST(Minimize, WarmStartedHyperParametersStillFindBranin) {
  const TestFunction branin = MakeTestFunction("branin");
  BoOptions o;
  o.warm_start_hyper = true;
  o.n_hyper_restarts = 0;
  int hits = 0;
  for (uint64_t seed = 0; seed < 5; ++seed) {
    const BoResult r = Minimize(Wrap(branin), branin.low, branin.high, o, seed);
    hits += r.evaluations[r.best].y - branin.optimum < 1e-2 ? 1 : 0;
  }
  EXPECT_GE(hits, 3);
}

TEST(Minimize, HandlesOneInitialPointOneDimensionAndAConstantObjective) {
  BoOptions o;
  o.n_initial = 1;
  o.n_calls = 8;
  o.n_candidates = 500;
  const Vec low = Vec::Constant(1, -2.0), high = Vec::Constant(1, 3.0);
  const BoResult r = Minimize([](std::span<const double> x) { return (x[0] - 1.0) * (x[0] - 1.0); }, low, high, o, 4);
  ASSERT_EQ(r.evaluations.size(), 8u);
  EXPECT_LT(r.evaluations[r.best].y, 0.05);  // a 1-d parabola is found within 7 guided calls
  const BoResult flat = Minimize([](std::span<const double>) { return 2.5; }, low, high, o, 4);
  ASSERT_EQ(flat.evaluations.size(), 8u);
  EXPECT_EQ(flat.evaluations[flat.best].y, 2.5);
  // Huge finite values are clamped for the GP and do not overflow the standardisation.
  const BoResult huge = Minimize([](std::span<const double> x) { return x[0] > 0 ? 1e300 : -x[0]; }, low, high, o, 4);
  ASSERT_EQ(huge.evaluations.size(), 8u);
  EXPECT_LE(huge.evaluations[huge.best].y, 2.0);
}

void ExpectInputError(const std::function<void()>& fn, const std::string& fragment) {
  try {
    fn();
    ADD_FAILURE() << "no InputError; expected one mentioning '" << fragment << "'";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(Minimize, RejectsBadOptionsNamingTheValue) {
  auto f = [](std::span<const double> x) { return x[0]; };
  const Vec low = Vec::Zero(2), high = Vec::Ones(2);
  auto run = [&](BoOptions o, Vec lo, Vec hi) { return [=] { Minimize(f, lo, hi, o, 0); }; };
  BoOptions o;
  o.n_calls = 5;
  ExpectInputError(run(o, low, high), "'calls' (5) is below 'initial' (10)");
  o = {};
  o.n_initial = 0;
  ExpectInputError(run(o, low, high), "'initial' must be >= 1, got 0");
  o = {};
  o.xi = -0.1;
  ExpectInputError(run(o, low, high), "'xi' must be >= 0, got -0.1");
  o = {};
  o.n_candidates = 0;
  ExpectInputError(run(o, low, high), "'candidates' must be >= 1, got 0");
  ExpectInputError(run({}, Vec{{0.0, 1.0}}, Vec{{1.0, 1.0}}), "dimension 1 has low 1 >= high 1");
  ExpectInputError(run({}, Vec{{0.0, -INFINITY}}, Vec{{1.0, 1.0}}), "non-finite");
  ExpectInputError(run({}, Vec(0), Vec(0)), "dimension 0");
  ExpectInputError(run({}, Vec::Zero(2), Vec::Ones(3)), "2 lower and 3 upper");
  ExpectInputError([&] { MinimizeRandom(f, low, high, 0, 0); }, "n_calls 0");
  o = {};
  o.method = "tpe";
  ExpectInputError(run(o, low, high), "'method' must be one of gp-ei, turbo, hesbo, got tpe");
  o = {};
  o.turbo_length_min = 1.0;
  ExpectInputError(run(o, low, high), "must satisfy min < init <= max");
}

TEST(TrustRegion, GrowsAfterSuccessesShrinksAfterFailuresAndAsksForARestart) {
  BoOptions o;  // side 0.8, min 2^-7, max 1.6, 3 successes, failures max(4, d)
  TrustRegion r(o, 2);
  EXPECT_EQ(r.failure_tolerance(), 4);
  EXPECT_EQ(TrustRegion(o, 30).failure_tolerance(), 30);
  r.Seed(10.0);
  r.Seed(12.0);  // the initial design sets the best and counts for nothing
  EXPECT_EQ(r.best(), 10.0);
  EXPECT_EQ(r.length(), 0.8);
  // A success must beat the best by more than 1e-3 |best|: 9.995 does not, 9.98 does.
  EXPECT_FALSE(r.Observe(9.995));
  EXPECT_TRUE(r.Observe(9.98));
  EXPECT_TRUE(r.Observe(9.0));
  EXPECT_EQ(r.length(), 0.8);
  EXPECT_TRUE(r.Observe(8.0));  // third consecutive success: doubled
  EXPECT_EQ(r.length(), 1.6);
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(r.Observe(7.0 - i));
  EXPECT_EQ(r.length(), 1.6);  // capped at the maximum
  for (int i = 0; i < 3; ++i) EXPECT_FALSE(r.Observe(100.0));
  EXPECT_TRUE(r.Observe(1.0));  // a success resets the failure count
  for (int i = 0; i < 3; ++i) EXPECT_FALSE(r.Observe(std::nan("")));
  EXPECT_EQ(r.length(), 1.6);
  EXPECT_FALSE(r.Observe(1.0));  // fourth consecutive failure: halved
  EXPECT_EQ(r.length(), 0.8);
  EXPECT_EQ(r.best(), 1.0);
  // Halving 7 more times takes the side from 0.8 to 0.00625 < 2^-7: restart.
  for (int halvings = 0; halvings < 7; ++halvings) {
    EXPECT_FALSE(r.NeedsRestart()) << halvings;
    for (int i = 0; i < 4; ++i) r.Observe(5.0);
  }
  EXPECT_DOUBLE_EQ(r.length(), 0.8 / 128);
  EXPECT_TRUE(r.NeedsRestart());
  r.Restart();
  EXPECT_EQ(r.length(), 0.8);
  EXPECT_TRUE(std::isinf(r.best()));
  EXPECT_TRUE(r.Observe(1e9));  // anything finite beats no best
}

TEST(Turbo, IsDeterministicSharesInitialPointsAndStaysInTheBox) {
  const TestFunction ackley = MakeTestFunction("ackley20");
  BoOptions o;
  o.method = "turbo";
  o.n_candidates = 2000;
  const BoResult a = Minimize(Wrap(ackley), ackley.low, ackley.high, o, 5);
  const BoResult b = Minimize(Wrap(ackley), ackley.low, ackley.high, o, 5);
  const BoResult ei = Minimize(Wrap(ackley), ackley.low, ackley.high, BoOptions{}, 5);
  ASSERT_EQ(a.evaluations.size(), 40u);
  for (size_t i = 0; i < a.evaluations.size(); ++i) {
    EXPECT_EQ(a.evaluations[i].x, b.evaluations[i].x) << i;
    EXPECT_TRUE((a.evaluations[i].x.array() >= ackley.low.array()).all() &&
                (a.evaluations[i].x.array() <= ackley.high.array()).all());
    if (i < 10) {
      EXPECT_EQ(a.evaluations[i].x, ei.evaluations[i].x) << i;
    }
  }
  // After the shared initial points the two methods propose different points.
  EXPECT_NE(a.evaluations[20].x, ei.evaluations[20].x);
}

TEST(Turbo, ShrinksOntoTheMinimumOfABowlAndRestartsWhenItCollapses) {
  // A 10-d bowl centred off the middle of the box: TuRBO closes in on it.
  const auto bowl = [](std::span<const double> x) {
    double s = 0.0;
    for (double v : x) s += (v - 0.3) * (v - 0.3);
    return s;
  };
  const Vec low = Vec::Constant(10, -1.0), high = Vec::Constant(10, 2.0);
  BoOptions o;
  o.method = "turbo";
  o.n_calls = 80;
  o.n_candidates = 2000;
  const BoResult r = Minimize(bowl, low, high, o, 1);
  const BoResult rnd = MinimizeRandom(bowl, low, high, 80, 1);
  EXPECT_LT(r.evaluations[r.best].y, 0.05);
  EXPECT_LT(r.evaluations[r.best].y, 0.1 * rnd.evaluations[rnd.best].y);
  // A constant objective never succeeds: the side halves every max(4, d) = 4 calls of a 2-d
  // search, reaches 0.8 / 128 after 7 halvings (28 calls) and restarts with new initial points.
  int calls = 0;
  BoOptions c;
  c.method = "turbo";
  c.n_initial = 3;
  c.n_calls = 3 + 28 + 3;
  c.n_candidates = 200;
  const BoResult flat = Minimize(
      [&](std::span<const double>) {
        ++calls;
        return 1.0;
      },
      Vec::Zero(2), Vec::Ones(2), c, 2);
  ASSERT_EQ(flat.evaluations.size(), 34u);
  // The restart's 3 points are uniform draws; before it, the proposals hug the incumbent.
  const Vec centre = flat.evaluations[0].x;  // the first best point (ties keep the first)
  EXPECT_LT((flat.evaluations[30].x - centre).cwiseAbs().maxCoeff(), 0.8 / 128);
  double spread = 0.0;
  for (int i = 31; i < 34; ++i) spread = std::max(spread, (flat.evaluations[i].x - centre).cwiseAbs().maxCoeff());
  EXPECT_GT(spread, 0.1);
  EXPECT_EQ(calls, 34);
}

/// HeSBO with an e-dim embedding, 15 calls (5 initial) and `candidates` EI candidates.
BoOptions HesboOptions(int e, int candidates) {
  BoOptions o;
  o.method = "hesbo";
  o.embedding_dims = e;
  o.n_calls = 15;
  o.n_initial = 5;
  o.n_candidates = candidates;
  return o;
}

TEST(Hesbo, EveryPointLiesOnTheEmbeddingAndARunIsDeterministic) {
  // 12 box dims into e = 3: each normalised coordinate is +-(its bucket's embedding value).
  const Vec low = Vec::LinSpaced(12, -2.0, 0.0), high = Vec::LinSpaced(12, 1.0, 5.0);
  const BoOptions o = HesboOptions(3, 500);
  const auto f = [](std::span<const double> x) { return std::sin(x[0]) + x[5] * x[5] - x[11]; };
  const BoResult a = Minimize(f, low, high, o, 4);
  const BoResult b = Minimize(f, low, high, o, 4);
  const HashingEmbedding h = HashingEmbedding::Draw(12, 3, 4);
  ASSERT_EQ(h.bucket.size(), 12u);
  ASSERT_EQ(a.evaluations.size(), 15u);
  for (size_t i = 0; i < a.evaluations.size(); ++i) {
    const Vec& x = a.evaluations[i].x;
    EXPECT_EQ(x, b.evaluations[i].x) << i;
    EXPECT_EQ(a.evaluations[i].y, f(std::span<const double>(x.data(), 12))) << i;
    Vec y = Vec::Constant(3, std::nan(""));  // the embedding point, read off the first dim of each bucket
    for (int j = 0; j < 12; ++j) {
      const double u = (x[j] - 0.5 * (low[j] + high[j])) / (0.5 * (high[j] - low[j]));
      EXPECT_LE(std::abs(u), 1.0 + 1e-12);
      const int k = h.bucket[static_cast<size_t>(j)];
      if (std::isnan(y[k])) y[k] = u * h.sign[static_cast<size_t>(j)];
      EXPECT_NEAR(u, h.sign[static_cast<size_t>(j)] * y[k], 1e-12) << i << " dim " << j;
    }
  }
  EXPECT_EQ(EmbeddingDims(BoOptions{}, 44), 9);  // the default: 20% of the dims
  EXPECT_EQ(EmbeddingDims(BoOptions{}, 2), 1);
}

TEST(Hesbo, FindsTheMinimumOfOneActiveDimOfTwentyThroughAOneDimEmbedding) {
  // f depends on x_0 alone; a 1-d embedding is a line through the box whose first coordinate
  // sweeps [-1, 1], so 1-d GP-EI along it reaches the minimum within 15 calls.
  const auto f = [](std::span<const double> x) { return (x[0] - 0.3) * (x[0] - 0.3); };
  const Vec low = Vec::Constant(20, -1.0), high = Vec::Constant(20, 1.0);
  const BoOptions o = HesboOptions(1, 1000);
  for (const uint64_t seed : {1, 2, 3}) {
    const BoResult r = Minimize(f, low, high, o, seed);
    EXPECT_LT(r.evaluations[r.best].y, 1e-3) << seed;
  }
}

}  // namespace
}  // namespace advshield::bo
