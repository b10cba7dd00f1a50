// Feature ranking by importance: "top-k:K" and "top-pct:P" selectors.
#include <algorithm>
#include <cmath>
#include <numeric>

#include "advshield/core/error.h"
#include "advshield/core/parse.h"
#include "advshield/forest/forest.h"

namespace advshield::forest {
namespace {

[[noreturn]] void Malformed(const std::string& selector) {
  ThrowInput("feature selector '{}' is malformed; use top-k:K (integer K >= 1) or top-pct:P (0 < P <= 100)", selector);
}

}  // namespace

int FeatureSelector::Count(int d) const {
  if (d < 1) ThrowInput("feature selection needs at least one feature, got {}", d);
  if (!by_percent) {
    if (k > d)
      ThrowInput("feature selector top-k:{} asks for more features than the {} available; use K <= {}", k, d, d);
    return k;
  }
  // tolerance so that e.g. 30% of 10 keeps exactly 3 despite rounding of P * d / 100
  const double want = percent * static_cast<double>(d) / 100.0;
  const int count = static_cast<int>(std::ceil(want - 1e-9));
  return std::clamp(count, 1, d);
}

FeatureSelector ParseFeatureSelector(const std::string& selector) {
  const std::string text = Trim(selector);
  FeatureSelector s;
  constexpr std::string_view kTopK = "top-k:", kTopPct = "top-pct:";
  if (text.starts_with(kTopK)) {
    const std::string value = text.substr(kTopK.size());
    if (value.empty() || value.size() > 9 ||
        !std::all_of(value.begin(), value.end(), [](char c) { return c >= '0' && c <= '9'; })) {
      Malformed(selector);
    }
    s.k = std::stoi(value);
    if (s.k < 1) Malformed(selector);
    return s;
  }
  if (text.starts_with(kTopPct)) {
    const std::string value = text.substr(kTopPct.size());
    double p = 0.0;
    try {
      p = ParseFinite(value, "feature selector percentage");
    } catch (const InputError&) {
      Malformed(selector);
    }
    if (!(p > 0.0 && p <= 100.0)) Malformed(selector);
    s.by_percent = true;
    s.percent = p;
    return s;
  }
  Malformed(selector);
}

std::vector<int> TopFeatures(const Vec& importance, const std::string& selector) {
  const FeatureSelector s = ParseFeatureSelector(selector);
  const int d = static_cast<int>(importance.size());
  if (d == 0) ThrowInput("feature selection: the importance vector is empty; fit the forest on at least one feature");
  if (!importance.allFinite()) ThrowInput("feature selection: importances contain NaN or infinite values");
  const int count = s.Count(d);
  std::vector<int> order(d);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return importance[a] > importance[b]; });
  order.resize(count);
  return order;
}

}  // namespace advshield::forest
