#include "advshield/core/stats.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "advshield/core/rng.h"

namespace advshield {
namespace {

TEST(ClopperPearson, ZeroSuccessesHasClosedForm) {
  // For k = 0 the upper bound solves (1 - p)^n = alpha / 2.
  const Rate r = ClopperPearson(0, 10);
  EXPECT_DOUBLE_EQ(r.lo, 0.0);
  EXPECT_NEAR(r.hi, 1.0 - std::pow(0.025, 1.0 / 10.0), 1e-12);
}

TEST(ClopperPearson, AllSuccessesHasClosedForm) {
  const Rate r = ClopperPearson(20, 20);
  EXPECT_NEAR(r.lo, std::pow(0.025, 1.0 / 20.0), 1e-12);
  EXPECT_DOUBLE_EQ(r.hi, 1.0);
}

TEST(ClopperPearson, MatchesReferenceValue) {
  // scipy.stats.beta.ppf(0.025, 5, 16), beta.ppf(0.975, 6, 15): 5 of 20.
  const Rate r = ClopperPearson(5, 20);
  EXPECT_NEAR(r.value, 0.25, 1e-15);
  EXPECT_NEAR(r.lo, 0.08657146910, 1e-8);
  EXPECT_NEAR(r.hi, 0.49104587317, 1e-8);
}

TEST(Rng, SameSeedSameStreamAndStreamsDiffer) {
  Rng a(7), b(7), c(StreamSeed(7, 1));
  for (int i = 0; i < 100; ++i) {
    const uint64_t x = a.Next();
    EXPECT_EQ(x, b.Next());
    EXPECT_NE(x, c.Next());
  }
  EXPECT_NE(StreamSeed(1, 0), StreamSeed(1, 1));
  EXPECT_NE(StreamSeed(1, 0), StreamSeed(2, 0));
}

TEST(Rng, UniformAndNormalMoments) {
  Rng r(123);
  const int n = 200000;
  double su = 0, sn = 0, sn2 = 0;
  for (int i = 0; i < n; ++i) {
    const double u = r.Uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    su += u;
    const double z = r.Normal();
    sn += z;
    sn2 += z * z;
  }
  EXPECT_NEAR(su / n, 0.5, 0.005);
  EXPECT_NEAR(sn / n, 0.0, 0.01);
  EXPECT_NEAR(sn2 / n, 1.0, 0.01);
}

TEST(Stats, MeanStdAndQuantile) {
  const std::vector<double> v{1, 2, 3, 4};
  const MeanStd m = ComputeMeanStd(v);
  EXPECT_DOUBLE_EQ(m.mean, 2.5);
  EXPECT_DOUBLE_EQ(m.std, std::sqrt(1.25));
  EXPECT_DOUBLE_EQ(Quantile(v, 0.5), 2.5);
  EXPECT_DOUBLE_EQ(Quantile(v, 0.25), 1.75);
  // Diverged episodes have min robustness -inf: quantiles over them are -inf, not NaN.
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_EQ(Quantile(std::vector<double>{-inf, -inf}, 0.5), -inf);
  EXPECT_EQ(Quantile(std::vector<double>{-inf, 1.0}, 0.5), -inf);
  EXPECT_EQ(Quantile(std::vector<double>{-inf, 1.0, 3.0}, 0.5), 1.0);
  EXPECT_EQ(Quantile(std::vector<double>{1.0, inf}, 0.25), inf);
  EXPECT_TRUE(std::isnan(Quantile(std::vector<double>{-inf, inf}, 0.5)));
}

}  // namespace
}  // namespace advshield
