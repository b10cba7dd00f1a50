// Bayesian optimisation of a black-box function over a box: scikit-optimize's
// gp_minimize(acq_func="EI") reproduced (bo-skopt-reference.md), plus opt-in improvements.
// See docs/bo.md for the algorithm, the defaults and the differences from skopt.
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "advshield/bo/gp.h"
#include "advshield/core/schema.h"
#include "advshield/core/types.h"

namespace advshield::bo {

/// Settings of Minimize. The defaults are scikit-optimize gp_minimize with acq_func="EI" (the
/// paper's setting); every field marked "improvement" is off by default.
struct BoOptions {
  int n_calls = 40;                   ///< Total evaluations of the objective.
  int n_initial = 10;                 ///< Uniform random points evaluated first (>= 1, <= n_calls).
  double xi = 0.01;                   ///< EI exploration margin, original y units (>= 0).
  int n_candidates = 10000;           ///< Uniform acquisition candidates per iteration (>= 1).
  int n_acq_restarts = 5;             ///< L-BFGS refinements of the best candidates (0: best candidate only).
  int acq_maxiter = 20;               ///< Iteration budget of each refinement (NLopt evaluation cap 2 * maxiter).
  int n_hyper_restarts = 2;           ///< Extra random starts of the marginal-likelihood fit (3 runs in all).
  bool fit_noise = true;              ///< skopt noise="gaussian": white noise fitted in [1e-5, 1e5].
  double noise = 1e-10;               ///< Fixed white-noise variance (standardised y) when !fit_noise (>= 0).
  Kernel kernel = Kernel::kMatern52;  ///< Correlation function (skopt: Matern nu = 2.5).

  // ---- improvements, all off by default ----
  /// Improvement: start the first likelihood run from the previous iteration's theta instead of
  /// skopt's fixed (c = 1, l = 1, noise = 1). Combine with n_hyper_restarts = 0 for one run per fit.
  bool warm_start_hyper = false;
  /// Improvement: never propose a point within duplicate_tol (max-norm, normalised [0,1] units) of
  /// an evaluated one; take the next refined point, else a uniform random point.
  bool avoid_duplicates = false;
  double duplicate_tol = 1e-6;  ///< Duplicate radius for avoid_duplicates (normalised units, > 0).
};

/// The schema of BoOptions (core/schema.h): the `bo.*` config keys and the attack's and
/// `bench bo`'s flags. The kernel is chosen by `bench bo --kernel` only.
template <class V>
void VisitFields(V& v, BoOptions& o) {
  v("calls", o.n_calls, "evaluations of the objective per run (per attacked state)", schema::AtLeast(1));
  v("initial", o.n_initial, "uniform random points evaluated first (<= calls)", schema::AtLeast(1));
  v("xi", o.xi, "EI exploration margin, objective units", schema::AtLeast(0));
  v("candidates", o.n_candidates, "uniform acquisition candidates per iteration", schema::AtLeast(1));
  v("acq_restarts", o.n_acq_restarts, "L-BFGS refinements of the best candidates (0: best candidate only)",
    schema::AtLeast(0));
  v("acq_maxiter", o.acq_maxiter, "iteration budget of each refinement", schema::AtLeast(1));
  v("hyper_restarts", o.n_hyper_restarts, "extra random starts of the marginal-likelihood fit", schema::AtLeast(0));
  v("fit_noise", o.fit_noise, "fit the GP's white noise in [1e-5, 1e5] (skopt noise=\"gaussian\")");
  v("noise", o.noise, "fixed white-noise variance (standardised y) without fit_noise", schema::AtLeast(0));
  v("warm_start", o.warm_start_hyper, "improvement: start the likelihood fit from the previous theta");
  v("avoid_duplicates", o.avoid_duplicates, "improvement: never re-propose an evaluated point");
  v("duplicate_tol", o.duplicate_tol, "duplicate radius of avoid_duplicates, normalised units", schema::Above(0));
}

/// Checks every rule of the schema and initial <= calls; InputError "`where`: 'NAME' ..." with
/// each field spelt by `name_of` (a config key, a CLI flag).
void CheckBoOptions(const BoOptions& options, const std::string& where,
                    const schema::NameOf& name_of = schema::AsNamed);

/// One evaluation of the objective.
struct Evaluation {
  Vec x;     ///< Point, original units (size d).
  double y;  ///< Objective value as returned (may be +-inf or NaN).
};

/// Outcome of a run.
struct BoResult {
  std::vector<Evaluation> evaluations;  ///< In call order.
  int best = -1;                        ///< Index of the smallest y (NaN counts as +inf; -1 if none).
  double cpu_seconds = 0;               ///< CPU time of the calling thread, including the objective.
  int likelihood_evaluations = 0;       ///< Marginal-likelihood evaluations of all fits.
  int acquisition_evaluations = 0;      ///< EI gradient evaluations of all refinements.
};

/// Objective to minimise; x in original units (size d). Called serially from the calling thread.
/// It may return +-inf or NaN (e.g. a diverged simulation): see Minimize.
using Objective = std::function<double(std::span<const double> x)>;
/// Called after every evaluation with its 0-based index; returning false stops the run.
using Callback = std::function<bool(const Evaluation& e, int call_index)>;

/// Checks the options against the box; throws InputError naming the bad value and the fix.
void ValidateOptions(const Vec& low, const Vec& high, const BoOptions& options);

/// Minimises `f` over the box [low, high] (d = low.size() >= 1) with GP-EI Bayesian optimisation:
/// n_initial uniform points, then one GP fit and one EI maximisation per call.
/// Deterministic for a seed (independent streams for the points/candidates and for the fixed
/// likelihood restarts). Non-finite values are kept as returned in the result; the GP sees NaN and
/// +inf as the largest finite value observed so far, -inf as the smallest (0 if none is finite),
/// and finite values clamped to [-1e100, 1e100].
/// Throws InputError (ValidateOptions) on bad options; exceptions thrown by f or the callback
/// propagate unchanged. Thread-safe: concurrent calls share no state.
BoResult Minimize(const Objective& f, const Vec& low, const Vec& high, const BoOptions& options, uint64_t seed,
                  const Callback& callback = {});

/// Random-search baseline with the same contract: n_calls uniform points in [low, high], drawn from
/// the same stream as Minimize's initial points (so both share their first n_initial points).
BoResult MinimizeRandom(const Objective& f, const Vec& low, const Vec& high, int n_calls, uint64_t seed,
                        const Callback& callback = {});

}  // namespace advshield::bo
