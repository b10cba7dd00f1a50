#include "advshield/spec/spec.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "advshield/core/error.h"

namespace advshield {
namespace {

const Names kVars{"x", "y", "z"};

double Rob(const std::string& text, std::vector<double> v, SpecOptions o = {}) {
  return Spec::Parse(text, kVars, o).Robustness(v);
}

TEST(Spec, StrictComparisonsAreSignedMargins) {
  EXPECT_DOUBLE_EQ(Rob("x < 2", {0.5, 0, 0}), 1.5);
  EXPECT_DOUBLE_EQ(Rob("x > 2", {0.5, 0, 0}), -1.5);
  EXPECT_DOUBLE_EQ(Rob("2 > x", {0.5, 0, 0}), 1.5);
}

TEST(Spec, EqualityAndInequalityFollowThePaper) {
  EXPECT_DOUBLE_EQ(Rob("x == 1", {1, 0, 0}), 1.0);  // delta * [t = t']
  EXPECT_DOUBLE_EQ(Rob("x == 1", {1.5, 0, 0}), 0.0);
  SpecOptions o;
  o.delta = 0.25;
  EXPECT_DOUBLE_EQ(Rob("x == 1", {1, 0, 0}, o), 0.25);
  EXPECT_DOUBLE_EQ(Rob("x != 1", {3, 0, 0}), 2.0);  // max(t'-t, t-t')
  EXPECT_DOUBLE_EQ(Rob("x != 1", {1, 0, 0}), 0.0);
}

TEST(Spec, NonStrictLiteralAndStlSemantics) {
  // Literal definition: L(t <= t') = max(t' - t, delta [t = t']): 0 when violated.
  EXPECT_DOUBLE_EQ(Rob("x <= 1", {0.25, 0, 0}), 0.75);
  EXPECT_DOUBLE_EQ(Rob("x <= 1", {1, 0, 0}), 1.0);
  EXPECT_DOUBLE_EQ(Rob("x <= 1", {3, 0, 0}), 0.0);
  EXPECT_DOUBLE_EQ(Rob("x >= 1", {3, 0, 0}), 2.0);
  EXPECT_DOUBLE_EQ(Rob("x >= 1", {0, 0, 0}), 0.0);
  SpecOptions stl;
  stl.semantics = SpecSemantics::kStl;
  EXPECT_DOUBLE_EQ(Rob("x <= 1", {3, 0, 0}, stl), -2.0);
  EXPECT_DOUBLE_EQ(Rob("x >= 1", {0, 0, 0}, stl), -1.0);
  EXPECT_DOUBLE_EQ(Rob("x <= 1", {1, 0, 0}, stl), 0.0);
}

TEST(Spec, AndIsMinOrIsMaxWithPrecedence) {
  // && binds tighter than ||: x<1 || (y<1 && z<1).
  EXPECT_DOUBLE_EQ(Rob("x < 1 || y < 1 && z < 1", {5, 0, 0.5}), 0.5);
  EXPECT_DOUBLE_EQ(Rob("(x < 1 || y < 1) && z < 1", {5, 0, 0.5}), 0.5);
  EXPECT_DOUBLE_EQ(Rob("(x < 1 || y < 1) && z < 1", {5, 0, 3}), -2.0);
  EXPECT_DOUBLE_EQ(Rob("x > -0.5 && x < 0.5", {0.2, 0, 0}), 0.3);
}

TEST(Spec, ArithmeticAndFunctions) {
  EXPECT_DOUBLE_EQ(Rob("abs(x - y) < 1", {0.25, 1, 0}), 0.25);
  EXPECT_DOUBLE_EQ(Rob("(x + y) * 2 < 10", {1, 2, 0}), 4.0);
  EXPECT_DOUBLE_EQ(Rob("-x + 3 / 2 > 0", {1, 0, 0}), 0.5);
  EXPECT_DOUBLE_EQ(Rob("max(x, y, z) < 4", {1, 3, 2}), 1.0);
  EXPECT_DOUBLE_EQ(Rob("min(x, y) > 0", {1, 3, 0}), 1.0);
  EXPECT_NEAR(Rob("sqrt(x) + sin(y) + cos(z) < 10", {4, 0, 0}), 7.0, 1e-15);
  EXPECT_DOUBLE_EQ(Rob("x < 1e-3", {0, 0, 0}), 1e-3);
  EXPECT_DOUBLE_EQ(Rob("((x < 1))", {0, 0, 0}), 1.0);
}

TEST(Spec, PaperHopperPredicate) {
  const Names vars{"z", "pitch"};
  const Spec s = Spec::Parse("z > 0.8 && abs(pitch) < 1", vars);
  EXPECT_DOUBLE_EQ(s.Robustness(std::vector<double>{1.25, -0.5}), 0.45);
  EXPECT_DOUBLE_EQ(s.Robustness(std::vector<double>{1.25, -1.5}), -0.5);
  EXPECT_EQ(s.UsedVariables(), (Names{"z", "pitch"}));
}

TEST(Spec, NonFiniteStateIsMinusInfinity) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(Rob("x < 1 || y < 1", {nan, 0, 0}), -std::numeric_limits<double>::infinity());
}

void ExpectError(const std::string& text, const std::string& fragment) {
  try {
    Spec::Parse(text, kVars);
    FAIL() << "no error for " << text;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(Spec, ErrorsNamePositionAndProblem) {
  ExpectError("x < 1 && w > 2", "position 10");
  ExpectError("x < 1 && w > 2", "unknown variable 'w'; known variables: x, y, z");
  ExpectError("x < ", "position 5");
  ExpectError("x + 1", "expected a comparison");
  ExpectError("x = 1", "use '=='");
  ExpectError("x < 1 & y < 2", "use '&&'");
  ExpectError("foo(x) < 1", "unknown function 'foo'");
  ExpectError("abs(x, y) < 1", "exactly one argument");
  ExpectError("", "empty");
  ExpectError("x < 1 y < 2", "after a complete spec");
  ExpectError("(x < 1", "expected");
  ExpectError("x < 1 $", "unexpected character '$'");
}

}  // namespace
}  // namespace advshield
