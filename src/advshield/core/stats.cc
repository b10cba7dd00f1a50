#include "advshield/core/stats.h"

#include <algorithm>
#include <boost/math/special_functions/beta.hpp>
#include <cmath>
#include <limits>
#include <vector>

#include "advshield/core/error.h"

namespace advshield {

Rate ClopperPearson(int64_t count, int64_t total, double alpha) {
  ADVSHIELD_CHECK(count >= 0 && count <= total);
  Rate r;
  r.count = count;
  r.total = total;
  if (total == 0) return r;
  const double k = static_cast<double>(count);
  const double n = static_cast<double>(total);
  r.value = k / n;
  // Lower bound: the alpha/2 quantile of Beta(k, n-k+1); upper: 1-alpha/2 quantile of Beta(k+1, n-k).
  r.lo = count == 0 ? 0.0 : boost::math::ibeta_inv(k, n - k + 1.0, alpha / 2.0);
  r.hi = count == total ? 1.0 : boost::math::ibeta_inv(k + 1.0, n - k, 1.0 - alpha / 2.0);
  return r;
}

MeanStd ComputeMeanStd(std::span<const double> values) {
  MeanStd m;
  if (values.empty()) return m;
  double sum = 0.0;
  for (double v : values) sum += v;
  m.mean = sum / static_cast<double>(values.size());
  double ss = 0.0;
  for (double v : values) ss += (v - m.mean) * (v - m.mean);
  m.std = std::sqrt(ss / static_cast<double>(values.size()));
  return m;
}

double Quantile(std::span<const double> values, double q) {
  ADVSHIELD_CHECK(!values.empty() && q >= 0.0 && q <= 1.0);
  std::vector<double> v(values.begin(), values.end());
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const size_t i = static_cast<size_t>(std::floor(pos));
  const size_t j = std::min(i + 1, v.size() - 1);
  const double f = pos - static_cast<double>(i);
  if (f == 0.0 || v[i] == v[j]) return v[i];   // also when both are the same infinity (-inf - -inf is NaN)
  if (std::isinf(v[i]) || std::isinf(v[j])) {  // between an infinity and anything else: that infinity
    return std::isinf(v[i]) && std::isinf(v[j]) ? std::numeric_limits<double>::quiet_NaN()
                                                : (std::isinf(v[i]) ? v[i] : v[j]);
  }
  return v[i] + f * (v[j] - v[i]);
}

}  // namespace advshield
