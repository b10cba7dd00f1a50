// Bayesian optimisation of a black-box function over a box: scikit-optimize's
// gp_minimize(acq_func="EI") reproduced (docs/bo.md), plus opt-in improvements.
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
  /// The optimiser: "gp-ei" (the paper's: one GP over the whole box, EI over the whole box),
  /// "turbo" (TuRBO-1: the GP of the current restart's points and EI inside a trust region around
  /// its best point that grows on success and shrinks on failure) or "hesbo" (GP-EI in a random
  /// hashing embedding of embedding_dims dims; docs/bo.md).
  std::string method = "gp-ei";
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

  // ---- TuRBO-1 (method "turbo"); defaults of Eriksson et al. 2019 for one point per batch ----
  double turbo_length_init = 0.8;       ///< First side of the trust region (normalised units).
  double turbo_length_min = 0.0078125;  ///< 2^-7: a region whose side falls below this restarts.
  double turbo_length_max = 1.6;        ///< Largest side.
  int turbo_success_tolerance = 3;      ///< Consecutive successes that double the side.
  int turbo_failure_tolerance = 0;      ///< Consecutive failures that halve it; 0 = max(4, d).
  double turbo_perturb_dims = 20;       ///< Expected coordinates a candidate moves from the centre (of d).

  // ---- HeSBO (method "hesbo"; Nayebi et al. 2019) ----
  /// Dims of the embedding; 0 = 20% of the box's dims (at least 1), as the forest's top 20%.
  int embedding_dims = 0;
};

/// HeSBO's embedding of [-1,1]^e into the box: box dim i follows embedding coordinate bucket[i]
/// with sign sign[i], x_i = centre_i + sign_i y_bucket_i half-width_i, so every y in [-1,1]^e maps
/// into the box. Drawn from StreamSeed(seed, 2): each bucket uniform in [0, e), each sign +-1.
struct HashingEmbedding {
  std::vector<int> bucket;
  std::vector<double> sign;
  /// The embedding of `dims` box dims into `e` (1 <= e) for a seed.
  static HashingEmbedding Draw(int dims, int e, uint64_t seed);
  /// Writes the box point of y (size e) into x (size dims).
  void Map(const Vec& low, const Vec& high, std::span<const double> y, std::span<double> x) const;
};

/// The embedding's dims for a box of `dims` dims under `options` (embedding_dims, or its default).
int EmbeddingDims(const BoOptions& options, int dims);

/// TuRBO-1's trust region in [0,1]^d: its side, its success and failure counts, and the
/// rule that changes them. A success is a value below the region's best by more than
/// 1e-3 |best|. `success_tolerance` consecutive successes double the side (capped at
/// length_max), `failure_tolerance` consecutive failures halve it; a side below length_min
/// asks for a restart (a new initial design, the side back to length_init).
class TrustRegion {
 public:
  TrustRegion(const BoOptions& options, int dim);
  /// Records a value of the restart's initial design: it may set the best, it counts for nothing.
  void Seed(double y);
  /// Records the value of a point proposed inside the region; returns true when it was a success.
  bool Observe(double y);
  /// Starts afresh after a restart: no best value, the first side, zero counts.
  void Restart();
  double length() const { return length_; }
  double best() const { return best_; }  ///< Best value since the last restart (+inf: none).
  bool NeedsRestart() const { return length_ < length_min_; }
  int failure_tolerance() const { return failure_tolerance_; }

 private:
  double length_init_, length_min_, length_max_;
  int success_tolerance_, failure_tolerance_;
  double length_;
  double best_;
  int successes_ = 0, failures_ = 0;
};

/// The schema of BoOptions (core/schema.h): the `bo.*` config keys and the attack's and
/// `bench bo`'s flags. The kernel is chosen by `bench bo --kernel` only. Stage keys leave out
/// method and the turbo_* settings at the values they had when TuRBO was added (gp-ei and the
/// defaults), so a GP-EI run keeps the key it had before.
template <class V>
void VisitFields(V& v, BoOptions& o) {
  v("method", o.method, "optimiser: gp-ei (the paper's), turbo (trust-region BO) or hesbo (embedding, docs/bo.md)",
    schema::OneOf({"gp-ei", "turbo", "hesbo"}).UnkeyedAt("gp-ei"));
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
  v("turbo_length_init", o.turbo_length_init, "turbo: first side of the trust region, normalised units",
    schema::Above(0).UnkeyedAt("0.8"));
  v("turbo_length_min", o.turbo_length_min, "turbo: a side below this restarts the search",
    schema::Above(0).UnkeyedAt("0.0078125"));
  v("turbo_length_max", o.turbo_length_max, "turbo: largest side of the trust region",
    schema::Above(0).UnkeyedAt("1.6"));
  v("turbo_success_tolerance", o.turbo_success_tolerance, "turbo: consecutive successes that double the side",
    schema::AtLeast(1).UnkeyedAt("3"));
  v("turbo_failure_tolerance", o.turbo_failure_tolerance,
    "turbo: consecutive failures that halve the side (0 = max(4, dims))", schema::AtLeast(0).UnkeyedAt("0"));
  v("turbo_perturb_dims", o.turbo_perturb_dims, "turbo: expected coordinates a candidate moves from the centre",
    schema::Above(0).UnkeyedAt("20"));
  v("embedding_dims", o.embedding_dims, "hesbo: dims of the random embedding (0 = 20% of the box's dims)",
    schema::AtLeast(0).UnkeyedAt("0"));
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
/// n_initial uniform points, then one GP fit and one EI maximisation per call. With method
/// "turbo", TuRBO-1: the same n_initial points, then per call a GP fit on the points since the
/// last restart and EI inside the trust region (TrustRegion) centred at their best point, its
/// sides scaled by the GP's length scales (weights l_j / geometric mean, so the volume is
/// side^d) and clipped to the box; a collapsed region restarts with n_initial new uniform points
/// (the calls spent count), and the result keeps every evaluation. With method "hesbo", GP-EI
/// over [-1,1]^e (e = EmbeddingDims) of f composed with a HashingEmbedding; the result holds the
/// box points.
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
