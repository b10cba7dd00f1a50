// Expected improvement and its optimisation over [0,1]^d, as skopt's gp_minimize with
// acq_func="EI", acq_optimizer="lbfgs" does it (docs/bo.md "Algorithm").
#pragma once

#include <span>
#include <vector>

#include "advshield/bo/gp.h"
#include "advshield/core/rng.h"
#include "advshield/core/types.h"

namespace advshield::bo {

/// Expected improvement below y_best - xi of a normal N(mu, sigma^2) (all in original y units):
/// I = y_best - xi - mu, z = I / sigma, EI = I Phi(z) + sigma phi(z); 0 when sigma <= 0.
/// dei_dmu, dei_dsigma (optional) receive -Phi(z) and phi(z) (0 when sigma <= 0).
double ExpectedImprovement(double mu, double sigma, double y_best, double xi, double* dei_dmu = nullptr,
                           double* dei_dsigma = nullptr);

/// EI of the GP posterior at u (size d) and its gradient w.r.t. u (size d, optional; all zero
/// where sigma is 0, as in skopt).
double ExpectedImprovementAt(Gp& gp, std::span<const double> u, double y_best, double xi, double* grad = nullptr);

/// Settings of the acquisition search; defaults are skopt's (n_points, n_restarts_optimizer, maxiter).
struct AcquisitionOptions {
  double xi = 0.01;          ///< EI exploration margin, original y units.
  int n_candidates = 10000;  ///< Uniform candidates drawn per proposal.
  int n_restarts = 5;        ///< L-BFGS refinements started from the best candidates (0: argmax only).
  int maxiter = 20;          ///< Iteration budget of each refinement (NLopt evaluation cap = 2 * maxiter).
  int block = 256;           ///< Candidates evaluated per block (memory/speed only, no effect on results).
  /// The search region: empty = [0,1]^d, otherwise the box [lower, upper] inside [0,1]^d (a
  /// trust region) around `center`.
  Vec lower, upper, center;
  /// With a region: the chance that a candidate's coordinate is drawn uniformly in the region
  /// rather than kept at the center's (TuRBO's perturbation mask; at least one coordinate of
  /// every candidate is drawn). 1 = every coordinate.
  double perturb_prob = 1.0;
};

/// One proposal: the refined points, best first, with their EI.
struct Proposal {
  std::vector<Vec> points;   ///< Refined points in [0,1]^d, sorted by decreasing EI (>= 1 entry).
  std::vector<double> ei;    ///< EI of each point (original y units).
  int ei_evaluations = 0;    ///< Gradient evaluations spent in the refinements.
  int exact_candidates = 0;  ///< Candidates that needed their exact sigma (the rest were screened out).
};

/// Maximises EI: draws n_candidates uniform points in [0,1]^d from `rng` (d draws per point;
/// with a region, 2 d draws: the mask and the value of each coordinate), evaluates EI on all
/// of them in blocks, refines the n_restarts best with bounded L-BFGS (NLopt LD_LBFGS, vector
/// storage 10) and returns the refined points, best first, clipped to the region.
Proposal MaximizeEi(Gp& gp, double y_best, const AcquisitionOptions& options, Rng& rng);

}  // namespace advshield::bo
