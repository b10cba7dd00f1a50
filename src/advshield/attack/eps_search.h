// Epsilon selection (docs/pipeline.md): start at eps0, perturb initial states randomly
// `trials` times for every victim; if some victim shows no unsafe rollout, add `step` and
// repeat, up to `max_eps`.
#pragma once

#include <string>
#include <vector>

#include "advshield/envs/env.h"
#include "advshield/policy/policy.h"
#include "advshield/spec/spec.h"

namespace advshield {

struct EpsSearchOptions {
  double start = 0.001;  ///< First eps tried.
  double step = 0.0005;  ///< Increment.
  double max_eps = 0.1;  ///< Give up above this.
  int trials = 1000;     ///< Perturbed initial states per victim and eps.
  int horizon = -1;      ///< Rollout length (-1 = the env's horizon).
  uint64_t seed = 0;     ///< Trial i uses Reset(StreamSeed(seed, i)) and its own delta stream.
  int threads = 1;
};

/// Unsafe counts per eps tried (rows) and victim (columns), and the selected eps.
struct EpsSearchResult {
  std::vector<double> eps_tried;
  std::vector<std::vector<int64_t>> unsafe;  ///< unsafe[e][v] of `trials`.
  bool found = false;
  double eps = 0.0;  ///< The first eps at which every victim had an unsafe rollout (if found).
};

/// Runs the search. Trials use common random numbers: the same initial states and the same
/// unit perturbation directions (scaled by eps) for every victim and every eps.
EpsSearchResult EpsSearch(const Env& env, const std::vector<const Policy*>& victims, const Spec& spec,
                          const Names& filter, const EpsSearchOptions& options);

}  // namespace advshield
