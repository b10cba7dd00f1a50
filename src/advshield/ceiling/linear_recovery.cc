#include "advshield/ceiling/linear_recovery.h"

#include <glpk.h>

#include <cmath>
#include <limits>
#include <memory>

#include "advshield/core/error.h"
#include "advshield/envs/classic/linear_env.h"
#include "advshield/spec/spec.h"

namespace advshield {

namespace {

/// Owns a GLPK problem; frees GLPK's per-thread environment afterwards so that worker
/// threads keep no GLPK memory between solves.
class GlpkProblem {
 public:
  GlpkProblem() : lp_(glp_create_prob()) { glp_term_out(GLP_OFF); }
  ~GlpkProblem() {
    glp_delete_prob(lp_);
    glp_free_env();
  }
  GlpkProblem(const GlpkProblem&) = delete;
  GlpkProblem& operator=(const GlpkProblem&) = delete;
  glp_prob* get() const { return lp_; }

 private:
  glp_prob* lp_;
};

/// Sparse triplets in GLPK's 1-based layout (index 0 unused).
struct Triplets {
  std::vector<int> rows{0}, cols{0};
  std::vector<double> values{0.0};
  void Add(int r, int c, double v) {
    if (v == 0.0) return;
    rows.push_back(r);
    cols.push_back(c);
    values.push_back(v);
  }
};

/// Solves `lp` (maximisation); returns the objective, or -inf when it has no feasible point.
/// `exact` runs GLPK's rational simplex from the current basis. GLPK's presolver is not used:
/// it drops rows it judges implied within a tolerance of about 1e-3 relative, and so can
/// report a slack of 1e-4 for a state that violates a predicate by 1e-4 one step later.
double Solve(glp_prob* lp, bool exact) {
  glp_smcp parm;
  glp_init_smcp(&parm);
  parm.msg_lev = GLP_MSG_OFF;
  // A deterministic bound on the pivots: far above what a well-posed recovery LP takes (a few
  // times its size), it stops a badly scaled one (system_fuzz found a system whose simplex ran
  // for minutes) with the error below instead of a hang.
  parm.it_lim = 50 * (glp_get_num_rows(lp) + glp_get_num_cols(lp)) + 10000;
  int rc = 0;
  if (exact) {
    rc = glp_exact(lp, &parm);
  } else {
    glp_scale_prob(lp, GLP_SF_AUTO);
    glp_adv_basis(lp, 0);  // a triangular starting basis: about 1.7x fewer pivots than the standard one here
    rc = glp_simplex(lp, &parm);
    if (rc != 0) {  // e.g. a singular basis: retry once from the standard basis
      glp_std_basis(lp);
      rc = glp_simplex(lp, &parm);
    }
  }
  if (rc == GLP_EITLIM) {
    ThrowInput(
        "recovery LP: GLPK's simplex did not finish in {} pivots; the model is probably badly scaled (entries "
        "of very different magnitudes)",
        parm.it_lim);
  }
  if (rc != 0) ThrowInput("recovery LP: GLPK's simplex failed (code {}); the model may be badly scaled", rc);
  const int status = glp_get_status(lp);
  if (status == GLP_OPT) return glp_get_obj_val(lp);
  if (status == GLP_NOFEAS || status == GLP_INFEAS) return -std::numeric_limits<double>::infinity();
  ThrowInput("recovery LP: GLPK ended with status {} (expected optimal or infeasible)", status);
}

}  // namespace

double LinearSafetyProblem::Margin(const Vec& x) const {
  double m = std::numeric_limits<double>::infinity();
  for (Eigen::Index r = 0; r < G.rows(); ++r) {
    const double slack = h[r] - G.row(r).dot(x);
    if (strict[static_cast<size_t>(r)]) {
      m = std::min(m, slack);
    } else if (!(slack >= 0.0)) {
      return -std::numeric_limits<double>::infinity();
    }
  }
  return std::isnan(m) ? -std::numeric_limits<double>::infinity() : m;
}

LinearSafetyProblem LinearSafetyProblem::FromEnv(const LinearEnv& env, const Spec& spec) {
  const auto preds = spec.AffineConjunction();
  if (!preds) {
    ThrowInput(
        "spec \"{}\" is not a conjunction of linear predicates (no ||, ==, != or nonlinear terms), so the "
        "exact LP check does not apply; use --method sampling",
        spec.Text());
  }
  LinearSafetyProblem p;
  env.DiscreteModel(p.A, p.B);
  p.c = env.DiscreteOffset();
  p.action_bounds = env.Spec().action_bounds;
  // The env's variables are linear in its state: column i of V is Variables(e_i) - Variables(0).
  const int n = env.Spec().StateDim(), nv = env.Spec().NumVars();
  std::unique_ptr<Env> probe = env.Clone();
  std::vector<double> x(static_cast<size_t>(n), 0.0), v(static_cast<size_t>(nv));
  probe->SetState(x);
  probe->Variables(v);
  const Vec v0 = Eigen::Map<const Vec>(v.data(), nv);
  Mat V(nv, n);
  for (int i = 0; i < n; ++i) {
    x.assign(static_cast<size_t>(n), 0.0);
    x[static_cast<size_t>(i)] = 1.0;
    probe->SetState(x);
    probe->Variables(v);
    V.col(i) = Eigen::Map<const Vec>(v.data(), nv) - v0;
  }
  const auto rows = static_cast<Eigen::Index>(preds->size());
  p.G.resize(rows, n);
  p.h.resize(rows);
  for (Eigen::Index r = 0; r < rows; ++r) {
    const AffinePredicate& a = (*preds)[static_cast<size_t>(r)];
    const Vec c = Eigen::Map<const Vec>(a.coeffs.data(), nv);
    p.G.row(r) = c.transpose() * V;
    p.h[r] = a.bound - c.dot(v0);
    p.strict.push_back(a.strict ? 1 : 0);
  }
  return p;
}

RecoveryPlan SolveRecoveryLp(const LinearSafetyProblem& p, const Vec& x0, int window, bool hold_at_end,
                             const RecoveryObjective& objective) {
  ADVSHIELD_CHECK(window >= 1 && x0.size() == p.StateDim());
  const int n = p.StateDim(), m = p.ActionDim(), nr = static_cast<int>(p.G.rows());
  const int W = window;
  const int hold = hold_at_end ? m : 0;
  // Columns: u_t (t < W), x_t (1 <= t <= W), s, u_hold.
  const auto ucol = [&](int t, int j) { return 1 + t * m + j; };
  const auto xcol = [&](int t, int i) { return 1 + W * m + (t - 1) * n + i; };
  const int scol = W * m + W * n + 1;
  const auto hcol = [&](int j) { return scol + 1 + j; };
  // With an action price, u_t = p_t - q_t with p_t in [0, high] and q_t in [0, -low] (the
  // bounds straddle 0), priced by p_t + q_t = |u_t| at the optimum: columns, not rows.
  const bool priced = objective.action_l1 > 0.0;
  const auto qcol = [&](int t, int j) { return scol + hold + 1 + t * m + j; };
  // Per-step slacks s_t (t = 1..W) with s <= s_t, when the mean slack is also rewarded.
  const bool per_step = objective.per_step_weight > 0.0;
  const auto stcol = [&](int t) { return scol + hold + (priced ? W * m : 0) + t; };
  const int ncols = scol + hold + (priced ? W * m : 0) + (per_step ? W : 0);
  GlpkProblem owner;
  glp_prob* lp = owner.get();
  glp_set_obj_dir(lp, GLP_MAX);
  glp_add_cols(lp, ncols);
  for (int t = 0; t < W; ++t) {
    for (int j = 0; j < m; ++j) {
      const double lo = p.action_bounds.low[j], hi = p.action_bounds.high[j];
      if (priced) {
        ADVSHIELD_CHECK(lo <= 0.0 && hi >= 0.0, "a priced action needs bounds around 0");
        glp_set_col_bnds(lp, ucol(t, j), hi > 0.0 ? GLP_DB : GLP_FX, 0.0, hi);
        glp_set_col_bnds(lp, qcol(t, j), lo < 0.0 ? GLP_DB : GLP_FX, 0.0, -lo);
        glp_set_obj_coef(lp, ucol(t, j), -objective.action_l1);
        glp_set_obj_coef(lp, qcol(t, j), -objective.action_l1);
      } else {
        glp_set_col_bnds(lp, ucol(t, j), GLP_DB, lo, hi);
      }
    }
  }
  for (int t = 1; t <= W; ++t) {
    for (int i = 0; i < n; ++i) glp_set_col_bnds(lp, xcol(t, i), GLP_FR, 0.0, 0.0);
  }
  const double start_margin = objective.include_start ? p.Margin(x0) : kMarginCap;
  glp_set_col_bnds(lp, scol, GLP_UP, 0.0, std::min(objective.margin_cap, start_margin));
  glp_set_obj_coef(lp, scol, 1.0);
  for (int j = 0; j < hold; ++j) glp_set_col_bnds(lp, hcol(j), GLP_DB, p.action_bounds.low[j], p.action_bounds.high[j]);
  for (int t = 1; t <= W && per_step; ++t) {
    glp_set_col_bnds(lp, stcol(t), GLP_UP, 0.0, objective.margin_cap);
    glp_set_obj_coef(lp, stcol(t), objective.per_step_weight / W);
  }

  const int dyn_rows = W * n, spec_rows = W * nr, hold_rows = hold_at_end ? n : 0, min_rows = per_step ? W : 0;
  glp_add_rows(lp, dyn_rows + spec_rows + hold_rows + min_rows);
  Triplets tr;
  const Vec ax0 = p.A * x0;
  int row = 1;
  const bool affine = p.c.size() != 0;
  for (int t = 0; t < W; ++t) {  // x_{t+1} - A x_t - B u_t = c (A x0 + c on the right for t = 0)
    for (int i = 0; i < n; ++i, ++row) {
      tr.Add(row, xcol(t + 1, i), 1.0);
      if (t > 0) {
        for (int k = 0; k < n; ++k) tr.Add(row, xcol(t, k), -p.A(i, k));
      }
      for (int j = 0; j < m; ++j) {
        tr.Add(row, ucol(t, j), -p.B(i, j));
        if (priced) tr.Add(row, qcol(t, j), p.B(i, j));
      }
      const double rhs = (t == 0 ? ax0[i] : 0.0) + (affine ? p.c[i] : 0.0);
      glp_set_row_bnds(lp, row, GLP_FX, rhs, rhs);
    }
  }
  for (int t = 1; t <= W; ++t) {  // G x_t + s <= h (strict rows), G x_t <= h (the others)
    for (int r = 0; r < nr; ++r, ++row) {
      for (int i = 0; i < n; ++i) tr.Add(row, xcol(t, i), p.G(r, i));
      if (p.strict[static_cast<size_t>(r)]) tr.Add(row, per_step ? stcol(t) : scol, 1.0);
      glp_set_row_bnds(lp, row, GLP_UP, 0.0, p.h[r]);
    }
  }
  for (int i = 0; i < hold_rows; ++i, ++row) {  // (A - I) x_W + B u_hold = -c
    for (int k = 0; k < n; ++k) tr.Add(row, xcol(W, k), p.A(i, k) - (i == k ? 1.0 : 0.0));
    for (int j = 0; j < m; ++j) tr.Add(row, hcol(j), p.B(i, j));
    const double rhs = affine ? -p.c[i] : 0.0;
    glp_set_row_bnds(lp, row, GLP_FX, rhs, rhs);
  }
  for (int t = 1; t <= W && per_step; ++t, ++row) {  // s - s_t <= 0
    tr.Add(row, scol, 1.0);
    tr.Add(row, stcol(t), -1.0);
    glp_set_row_bnds(lp, row, GLP_UP, 0.0, 0.0);
  }
  glp_load_matrix(lp, static_cast<int>(tr.rows.size()) - 1, tr.rows.data(), tr.cols.data(), tr.values.data());

  RecoveryPlan plan;
  plan.decided_at = W;
  plan.lp_solves = 1;
  plan.margin = start_margin > kRecoveryTolerance ? Solve(lp, false) : -std::numeric_limits<double>::infinity();
  if (std::isfinite(plan.margin) && (priced || per_step)) plan.margin = glp_get_col_prim(lp, scol);
  if (std::isfinite(plan.margin) && std::abs(plan.margin - kRecoveryTolerance) < kExactCheckBand) {
    plan.margin = Solve(lp, true);
    if ((priced || per_step) && std::isfinite(plan.margin)) plan.margin = glp_get_col_prim(lp, scol);
    plan.exact_checked = true;
    ++plan.lp_solves;
  }
  plan.recoverable = plan.margin > kRecoveryTolerance;
  if (std::isfinite(plan.margin)) {  // the optimal plan, also when it is not safe
    plan.actions.resize(W + (hold_at_end ? 1 : 0), m);
    for (int t = 0; t < W; ++t) {
      for (int j = 0; j < m; ++j) {
        plan.actions(t, j) = glp_get_col_prim(lp, ucol(t, j)) - (priced ? glp_get_col_prim(lp, qcol(t, j)) : 0.0);
      }
    }
    for (int j = 0; j < hold; ++j) plan.actions(W, j) = glp_get_col_prim(lp, hcol(j));
    // Simplex values may sit a rounding error outside their bounds; the env would clip them.
    for (Eigen::Index t = 0; t < plan.actions.rows(); ++t) {
      for (int j = 0; j < m; ++j) {
        plan.actions(t, j) = std::clamp(plan.actions(t, j), p.action_bounds.low[j], p.action_bounds.high[j]);
      }
    }
  }
  return plan;
}

RecoveryPlan DecideLinearRecovery(const LinearSafetyProblem& p, const Vec& x0, int window, int first_prefix) {
  ADVSHIELD_CHECK(window >= 1 && first_prefix >= 1);
  int solves = 0;
  for (int len = std::min(first_prefix, window);; len = std::min(4 * len, window)) {
    RecoveryPlan open = SolveRecoveryLp(p, x0, len, false);
    solves += open.lp_solves;
    if (!open.recoverable || len == window) {
      open.lp_solves = solves;
      return open;
    }
    RecoveryPlan held = SolveRecoveryLp(p, x0, len, true);
    solves += held.lp_solves;
    if (held.recoverable) {
      // Certificate: the LP's len actions, then u_hold for the rest of the window.
      RowMat actions(window, p.ActionDim());
      actions.topRows(len) = held.actions.topRows(len);
      for (int t = len; t < window; ++t) actions.row(t) = held.actions.row(len);
      held.actions = std::move(actions);
      held.lp_solves = solves;
      return held;
    }
  }
}

}  // namespace advshield
