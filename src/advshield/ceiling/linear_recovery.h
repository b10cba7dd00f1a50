// Exact recoverability of a state of a linear env (docs/ceiling.md "Linear envs"): does some
// admissible action sequence keep an affine safety spec true over a window? Decided by linear
// programs solved with GLPK (maximise the smallest slack of the strict predicates along the
// window), with GLPK's exact rational simplex confirming the sign of a slack near zero.
#pragma once

#include <vector>

#include "advshield/core/types.h"

namespace advshield {

class LinearEnv;
class Spec;

/// x+ = A x + B u + c with u in `action_bounds`; safety on a state is G x < h on the rows with
/// strict[r] (their slack h_r - G_r x is the spec's robustness) and G x <= h on the others.
struct LinearSafetyProblem {
  Mat A;                        ///< n x n, one env step.
  Mat B;                        ///< n x m.
  Vec c;                        ///< n: the affine term (zeros for a linear system).
  Box action_bounds;            ///< Every action inside is applied unchanged by the env.
  Mat G;                        ///< r x n.
  Vec h;                        ///< r.
  std::vector<uint8_t> strict;  ///< r flags.

  int StateDim() const { return static_cast<int>(A.rows()); }
  int ActionDim() const { return static_cast<int>(B.cols()); }
  /// min over strict rows of h_r - G_r x, and -inf if a non-strict row fails (+inf without rows).
  double Margin(const Vec& x) const;

  /// The problem of a linear env and a spec that is a conjunction of affine predicates over
  /// the env's variables (which are linear in its state). Throws InputError naming the spec
  /// when it is not such a conjunction (|| or nonlinear terms).
  static LinearSafetyProblem FromEnv(const LinearEnv& env, const Spec& spec);
};

/// The outcome of one recovery LP or of a decision.
struct RecoveryPlan {
  bool recoverable = false;  ///< A sequence with every strict slack > kRecoveryTolerance exists.
  double margin = 0.0;       ///< The LP's optimal smallest slack (capped at kMarginCap); -inf if infeasible.
  RowMat actions;  ///< window x m: the optimal plan (a certificate when recoverable); empty if no LP was solved.
  bool exact_checked = false;  ///< The sign of `margin` was confirmed by the exact simplex.
  int lp_solves = 0;           ///< LPs solved for this plan.
  int decided_at = 0;          ///< Window length of the LP that decided (<= the window).
};

/// Slack that a strict predicate needs to count as satisfied: the strict inequalities of the
/// spec are the LP's rows G x + s <= h with s >= this margin.
inline constexpr double kRecoveryTolerance = 1e-9;
/// Slacks closer to zero than this are re-decided by the exact rational simplex.
inline constexpr double kExactCheckBand = 1e-7;
/// Upper bound on the slack variable (keeps the LP bounded when no strict row binds).
inline constexpr double kMarginCap = 1e3;

/// What the LP maximises: s (capped at `margin_cap`) minus `action_l1` times the sum of |u|
/// over the window. The ceiling uses the defaults (pure slack); the MPC fallback caps the
/// slack and prices the actions, so that it stops pushing once it is safe enough.
struct RecoveryObjective {
  double margin_cap = kMarginCap;
  double action_l1 = 0.0;
  /// The start state's own margin bounds s (the ceiling's question includes the start state);
  /// false plans from any start, also an unsafe one (a controller must act anyway).
  bool include_start = true;
  /// Weight of the mean per-step slack (each capped at margin_cap) beside the smallest one: with
  /// it a plan whose smallest slack is fixed by an unavoidable violation still brings the later
  /// steps back inside (the MPC uses it; 0 = the ceiling's pure max-min).
  double per_step_weight = 0.0;
};

/// One LP: maximise s subject to the dynamics from x0 over `window` steps, the actions in
/// their bounds, and the spec on the states 1..window with slack s on the strict rows; s is
/// also bounded by the start state's own margin. With `hold_at_end` the final state must also
/// be an equilibrium x = A x + B u_hold for some admissible u_hold, held ever after (so the
/// spec then holds on every later step); u_hold is returned as one extra row of actions.
/// With a non-default objective, `margin` is still the optimal plan's s.
RecoveryPlan SolveRecoveryLp(const LinearSafetyProblem& problem, const Vec& x0, int window, bool hold_at_end,
                             const RecoveryObjective& objective = {});

/// Decides recoverability of x0 over `window` steps exactly. Prefixes of growing length L
/// (first_prefix, 4x longer each time, up to the window) are tried: an infeasible prefix
/// proves the state unrecoverable (any full-window sequence solves its prefix); a prefix that
/// ends held at a safe equilibrium proves it recoverable (the certificate holds u_hold for the
/// remaining steps); otherwise the full window is solved. The certificate has `window` rows.
RecoveryPlan DecideLinearRecovery(const LinearSafetyProblem& problem, const Vec& x0, int window, int first_prefix = 25);

}  // namespace advshield
