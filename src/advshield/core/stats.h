// Statistics for honest reporting: binomial rates with exact intervals, summaries.
#pragma once

#include <cstdint>
#include <span>

namespace advshield {

/// A binomial proportion `count / total` with its exact 95% Clopper-Pearson interval.
struct Rate {
  int64_t count = 0;
  int64_t total = 0;
  double value = 0.0;  ///< count / total (0 when total == 0).
  double lo = 0.0;     ///< Lower end of the interval.
  double hi = 1.0;     ///< Upper end of the interval.
};

/// Clopper-Pearson interval at confidence 1 - alpha (default 95%). total may be 0: [0, 1].
Rate ClopperPearson(int64_t count, int64_t total, double alpha = 0.05);

/// Mean and (population, ddof = 0) standard deviation.
struct MeanStd {
  double mean = 0.0;
  double std = 0.0;
};
MeanStd ComputeMeanStd(std::span<const double> values);

/// Quantile q in [0, 1] by linear interpolation between order statistics (numpy default).
double Quantile(std::span<const double> values, double q);

}  // namespace advshield
