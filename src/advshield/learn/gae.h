// Generalised advantage estimation and running statistics: plain C++ (no libtorch), shared
// by the trainers and their tests.
#pragma once

#include <cmath>
#include <cstdint>
#include <span>
#include <vector>

#include "advshield/core/error.h"
#include "advshield/core/types.h"

namespace advshield::learn {

/// Advantages and value targets of one rollout of T steps.
struct GaeResult {
  std::vector<double> advantages;  ///< T.
  std::vector<double> returns;     ///< T: advantages + values (the critic's regression target).
};

/// GAE(gamma, lambda) over T steps. For step t: rewards[t] r_t, values[t] V(s_t),
/// next_values[t] V(s_{t+1}) of the true next state (also at a time-limit truncation),
/// terminated[t] true if s_{t+1} is terminal (no bootstrap), episode_end[t] true if the
/// episode ended after step t (terminated or truncated; the recursion is cut there).
///   delta_t = r_t + gamma (1 - terminated_t) V(s_{t+1}) - V(s_t)
///   A_t     = delta_t + gamma lambda (1 - episode_end_t) A_{t+1},   A_T = 0.
inline GaeResult ComputeGae(std::span<const double> rewards, std::span<const double> values,
                            std::span<const double> next_values, const std::vector<bool>& terminated,
                            const std::vector<bool>& episode_end, double gamma, double lambda) {
  const size_t T = rewards.size();
  ADVSHIELD_CHECK(values.size() == T && next_values.size() == T && terminated.size() == T && episode_end.size() == T);
  GaeResult r;
  r.advantages.assign(T, 0.0);
  r.returns.assign(T, 0.0);
  double next_adv = 0.0;
  for (size_t i = T; i-- > 0;) {
    const double boot = terminated[i] ? 0.0 : gamma * next_values[i];
    const double delta = rewards[i] + boot - values[i];
    const double adv = delta + (episode_end[i] ? 0.0 : gamma * lambda * next_adv);
    r.advantages[i] = adv;
    r.returns[i] = adv + values[i];
    next_adv = adv;
  }
  return r;
}

/// Running mean and variance of vectors (parallel-merge form of Welford's update, as in
/// rl-baselines3's RunningMeanStd: count starts at epsilon so the first update dominates).
struct RunningMeanStd {
  Vec mean;
  Vec var;
  double count = 1e-4;

  explicit RunningMeanStd(int dim = 0) : mean(Vec::Zero(dim)), var(Vec::Ones(dim)) {}
  /// Merges a batch (dim x n, one column per sample).
  void Update(const Mat& batch) {
    const double n = static_cast<double>(batch.cols());
    if (n == 0) return;
    const Vec bmean = batch.rowwise().mean();
    const Vec bvar = (batch.colwise() - bmean).array().square().rowwise().sum() / n;
    const double total = count + n;
    const Vec delta = bmean - mean;
    mean += delta * (n / total);
    const Vec m2 = var * count + bvar * n + delta.array().square().matrix() * (count * n / total);
    var = m2 / total;
    count = total;
  }
  /// Merges one sample.
  void Update(std::span<const double> x) {
    Mat b(static_cast<Eigen::Index>(x.size()), 1);
    for (size_t i = 0; i < x.size(); ++i) b(static_cast<Eigen::Index>(i), 0) = x[i];
    Update(b);
  }
};

}  // namespace advshield::learn
