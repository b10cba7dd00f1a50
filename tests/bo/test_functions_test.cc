#include "advshield/bo/test_functions.h"

#include <gtest/gtest.h>

#include <numbers>

#include "advshield/core/error.h"
#include "advshield/core/rng.h"

namespace advshield::bo {
namespace {

double At(const TestFunction& t, const Vec& x) { return t(std::span<const double>(x.data(), x.size())); }

TEST(TestFunctions, OptimaHoldAtTheirMinimisers) {
  for (const auto& name : TestFunctionNames()) {
    const TestFunction t = MakeTestFunction(name);
    ASSERT_EQ(t.low.size(), t.dim) << name;
    ASSERT_EQ(t.argmin.size(), t.dim) << name;
    EXPECT_TRUE((t.argmin.array() >= t.low.array()).all() && (t.argmin.array() <= t.high.array()).all()) << name;
    EXPECT_NEAR(At(t, t.argmin), t.optimum, 1e-6) << name;
    // No random point in the box beats the optimum.
    Rng rng(1);
    Vec x(t.dim);
    for (int k = 0; k < 2000; ++k) {
      for (int j = 0; j < t.dim; ++j) x[j] = rng.Uniform(t.low[j], t.high[j]);
      EXPECT_GE(At(t, x), t.optimum - 1e-9) << name;
    }
  }
}

TEST(TestFunctions, BraninHasThreeGlobalMinimisers) {
  const TestFunction t = MakeTestFunction("branin");
  const double pi = std::numbers::pi;
  for (const Vec& x : {Vec{{-pi, 12.275}}, Vec{{pi, 2.275}}, Vec{{9.42478, 2.475}}}) {
    EXPECT_NEAR(At(t, x), 0.397887, 1e-6);
  }
  EXPECT_NEAR(At(t, Vec{{0.0, 0.0}}), 55.602112642270264, 1e-9);  // (0 - 6)^2 + 10 (1 - t) cos 0 + 10
}

TEST(TestFunctions, HartmannMinimumIsKnownAndLocal) {
  const TestFunction t = MakeTestFunction("hartmann6");
  EXPECT_NEAR(t.optimum, -3.32237, 1e-5);
  for (int j = 0; j < 6; ++j) {
    Vec x = t.argmin;
    x[j] += 1e-3;
    EXPECT_GT(At(t, x), t.optimum);
  }
}

TEST(TestFunctions, ShiftedOptimaAreAwayFromTheCentre) {
  for (const char* name : {"rosenbrock10s", "ackley20s"}) {
    const TestFunction t = MakeTestFunction(name);
    const Vec centre = 0.5 * (t.low + t.high);
    const Vec u = (t.argmin - centre).cwiseQuotient(t.high - t.low);
    EXPECT_GT(u.cwiseAbs().minCoeff(), 0.1) << name;  // every coordinate at least 10% of the width off centre
    EXPECT_GT(At(t, centre), 1.0) << name;
  }
  EXPECT_NEAR(At(MakeTestFunction("ackley20"), Vec::Zero(20)), 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(At(MakeTestFunction("rosenbrock10"), Vec::Ones(10)), 0.0);
}

TEST(TestFunctions, Rosenbrock4In40ReadsOnlyItsFourDims) {
  const TestFunction t = MakeTestFunction("rosenbrock4in40");
  Vec x = Vec::Constant(40, 2.0);
  const double f = At(t, x);
  EXPECT_DOUBLE_EQ(f, 3 * (100.0 * 4.0 + 1.0));  // 3 terms of 100 (2 - 4)^2 + (1 - 2)^2
  for (int j = 0; j < 40; ++j) {
    Vec y = x;
    y[j] = -3.0;
    const bool active = j == 3 || j == 14 || j == 25 || j == 36;
    if (active) {
      EXPECT_NE(At(t, y), f) << j;
    } else {
      EXPECT_EQ(At(t, y), f) << j;
    }
  }
}

TEST(TestFunctions, UnknownNameIsAnInputErrorListingTheNames) {
  try {
    MakeTestFunction("sphere");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'sphere'"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("branin, hartmann6"), std::string::npos);
  }
}

}  // namespace
}  // namespace advshield::bo
