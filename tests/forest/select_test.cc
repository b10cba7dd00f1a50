#include <gtest/gtest.h>

#include "advshield/core/error.h"
#include "advshield/forest/forest.h"

namespace advshield::forest {
namespace {

TEST(TopFeatures, RanksByDecreasingImportanceWithStableTies) {
  Vec imp(6);
  imp << 0.1, 0.3, 0.05, 0.3, 0.25, 0.0;
  EXPECT_EQ(TopFeatures(imp, "top-k:1"), (std::vector<int>{1}));
  EXPECT_EQ(TopFeatures(imp, "top-k:4"), (std::vector<int>{1, 3, 4, 0}));
  EXPECT_EQ(TopFeatures(imp, "top-k:6"), (std::vector<int>{1, 3, 4, 0, 2, 5}));
  EXPECT_EQ(TopFeatures(imp, " top-k:2 "), (std::vector<int>{1, 3}));
}

TEST(TopFeatures, PercentRoundsUpAndKeepsAtLeastOne) {
  Vec imp = Vec::LinSpaced(10, 1.0, 0.1);                // feature 0 most important
  EXPECT_EQ(TopFeatures(imp, "top-pct:30").size(), 3u);  // exactly 3 despite 30*10/100 rounding
  EXPECT_EQ(TopFeatures(imp, "top-pct:31").size(), 4u);
  EXPECT_EQ(TopFeatures(imp, "top-pct:100").size(), 10u);
  EXPECT_EQ(TopFeatures(imp, "top-pct:0.5"), (std::vector<int>{0}));
  EXPECT_EQ(TopFeatures(imp, "top-pct:25"), (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(ParseFeatureSelector("top-pct:12.5").Count(8), 1);
  EXPECT_EQ(ParseFeatureSelector("top-pct:12.6").Count(8), 2);
}

TEST(TopFeatures, MalformedSelectorsAreInputErrors) {
  const Vec imp = Vec::Constant(5, 0.2);
  for (const char* bad : {"", "top-k", "top-k:", "top-k:0", "top-k:-1", "top-k:2.5", "top-k:3x", "top-k:9999999999",
                          "top-pct:0", "top-pct:-5", "top-pct:101", "top-pct:nan", "top-pct:abc", "top:3", "k:3"}) {
    EXPECT_THROW(TopFeatures(imp, bad), InputError) << bad;
  }
  try {
    TopFeatures(imp, "top-k:6");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("top-k:6 asks for more features than the 5 available"), std::string::npos)
        << e.what();
  }
  try {
    TopFeatures(imp, "best-3");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'best-3' is malformed; use top-k:K"), std::string::npos) << e.what();
  }
  EXPECT_THROW(TopFeatures(Vec(0), "top-k:1"), InputError);
  Vec nan = imp;
  nan[2] = std::nan("");
  EXPECT_THROW(TopFeatures(nan, "top-k:1"), InputError);
}

}  // namespace
}  // namespace advshield::forest
