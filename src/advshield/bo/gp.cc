#include "advshield/bo/gp.h"

#include <nlopt.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include "advshield/core/error.h"

namespace advshield::bo {
namespace {

constexpr double kSqrt3 = 1.7320508075688772;
constexpr double kSqrt5 = 2.23606797749979;
constexpr double kLog2Pi = 1.8378770664093453;

struct NloptDeleter {
  void operator()(nlopt_opt o) const { nlopt_destroy(o); }
};
using NloptPtr = std::unique_ptr<std::remove_pointer_t<nlopt_opt>, NloptDeleter>;

// Applies the kernel profile m(r) in place to an array of squared distances r2, using `r` as
// scratch of the same shape; the result is scaled by amp.
template <typename A, typename B>
void ProfileInPlace(Kernel kernel, double amp, A&& r2, B&& r) {
  switch (kernel) {
    case Kernel::kMatern52:
      r = r2.sqrt();
      r2 = amp * (1.0 + kSqrt5 * r + (5.0 / 3.0) * r2) * (-kSqrt5 * r).exp();
      break;
    case Kernel::kMatern32:
      r = r2.sqrt();
      r2 = amp * (1.0 + kSqrt3 * r) * (-kSqrt3 * r).exp();
      break;
    case Kernel::kRbf:
      r2 = amp * (-0.5 * r2).exp();
      break;
  }
}

// m(r) and h(r) = -m'(r)/r of every squared distance in r2 (vectorised); e is scratch.
template <typename A, typename M, typename H, typename E>
void ProfileArrays(Kernel kernel, const A& r2, M&& m, H&& h, E&& e) {
  switch (kernel) {
    case Kernel::kMatern52:
      m = r2.sqrt();  // r
      e = (-kSqrt5 * m).exp();
      h = (5.0 / 3.0) * (1.0 + kSqrt5 * m) * e;
      m = (1.0 + kSqrt5 * m + (5.0 / 3.0) * r2) * e;
      break;
    case Kernel::kMatern32:
      m = r2.sqrt();
      e = (-kSqrt3 * m).exp();
      h = 3.0 * e;
      m = (1.0 + kSqrt3 * m) * e;
      break;
    case Kernel::kRbf:
      m = (-0.5 * r2).exp();
      h = m;
      break;
  }
}

// m = L^-T (upper triangular) for a lower-triangular L (n x n), one column at a time:
// column i = (e_i - m(0:i, 0:i) L(i, 0:i)^T) / L_ii. Each column is one matrix-vector product, so
// there is no long chain of dependent operations (unlike column-wise forward substitution).
template <typename L>
void InvertLowerTransposed(const L& l, Vec* dinv, Mat* m) {
  const Eigen::Index n = l.rows();
  *dinv = l.diagonal().cwiseInverse();
  m->setZero();
  for (Eigen::Index i = 0; i < n; ++i) {
    if (i > 0) {
      m->col(i).head(i).noalias() = m->topLeftCorner(i, i) * l.row(i).head(i).transpose();
      m->col(i).head(i) *= -(*dinv)[i];
    }
    (*m)(i, i) = (*dinv)[i];
  }
}

}  // namespace

const char* KernelName(Kernel kernel) {
  switch (kernel) {
    case Kernel::kMatern52:
      return "matern52";
    case Kernel::kMatern32:
      return "matern32";
    case Kernel::kRbf:
      return "rbf";
  }
  return "?";
}

Kernel ParseKernel(std::string_view name) {
  for (Kernel k : {Kernel::kMatern52, Kernel::kMatern32, Kernel::kRbf}) {
    if (name == KernelName(k)) return k;
  }
  ThrowInput("kernel '{}' is not known; use matern52, matern32 or rbf", name);
}

void KernelProfile(Kernel kernel, double r, double* m, double* h) {
  switch (kernel) {
    case Kernel::kMatern52: {
      const double e = std::exp(-kSqrt5 * r);
      *m = (1.0 + kSqrt5 * r + (5.0 / 3.0) * r * r) * e;
      *h = (5.0 / 3.0) * (1.0 + kSqrt5 * r) * e;
      return;
    }
    case Kernel::kMatern32: {
      const double e = std::exp(-kSqrt3 * r);
      *m = (1.0 + kSqrt3 * r) * e;
      *h = 3.0 * e;
      return;
    }
    case Kernel::kRbf: {
      *m = std::exp(-0.5 * r * r);
      *h = *m;
      return;
    }
  }
}

Gp::Gp(const GpOptions& options) : options_(options) {}

void Gp::LogBounds(const GpOptions& o, int d, Vec* lower, Vec* upper) {
  const int p = d + (o.fit_noise ? 2 : 1);
  lower->resize(p);
  upper->resize(p);
  (*lower)[0] = std::log(o.amplitude_low);
  (*upper)[0] = std::log(o.amplitude_high);
  for (int j = 0; j < d; ++j) {
    (*lower)[1 + j] = std::log(o.length_low);
    (*upper)[1 + j] = std::log(o.length_high);
  }
  if (o.fit_noise) {
    (*lower)[d + 1] = std::log(o.noise_low);
    (*upper)[d + 1] = std::log(o.noise_high);
  }
}

void Gp::SetData(const Eigen::Ref<const Mat>& u, const Eigen::Ref<const Vec>& y) {
  ADVSHIELD_CHECK(u.cols() == y.size() && u.cols() >= 1 && u.rows() >= 1);
  const bool same_dim = d_ == static_cast<int>(u.rows());
  d_ = static_cast<int>(u.rows());
  n_ = static_cast<int>(u.cols());
  u_ = u;
  y_mean_ = y.mean();
  y_std_ = std::sqrt((y.array() - y_mean_).square().mean());
  if (!(y_std_ > 0.0) || !std::isfinite(y_std_)) y_std_ = 1.0;
  y_ = (y.array() - y_mean_) / y_std_;

  const int pairs = n_ * (n_ - 1) / 2;
  pair_sq_.resize(pairs, d_);
  pair_a_.resize(pairs);
  pair_b_.resize(pairs);
  int p = 0;
  for (int b = 0; b < n_; ++b) {
    for (int a = b + 1; a < n_; ++a, ++p) {
      pair_a_[p] = a;
      pair_b_[p] = b;
      pair_sq_.row(p) = (u_.col(a) - u_.col(b)).array().square().transpose();
    }
  }
  LogBounds(options_, d_, &lower_, &upper_);
  w_r2_.resize(pairs);
  w_m_.resize(pairs);
  w_h_.resize(pairs);
  w_g_.resize(pairs);
  w_gl_.resize(d_);
  w_dinv_.resize(n_);
  w_k_.resize(n_, n_);
  w_linv_.resize(n_, n_);
  w_kinv_.resize(n_, n_);
  p_k_.resize(n_);
  p_q_.resize(n_);
  p_tmp_.resize(n_);
  p_dk_.resize(n_, d_);
  b_k_.resize(0, n_);
  b_tmp_.resize(0, n_);
  if (!same_dim || theta_.size() != NumHyper()) theta_ = DefaultTheta();
  SetTheta(theta_);
}

void Gp::Unpack(const Vec& theta) {
  amp_ = std::exp(theta[0]);
  inv_l2_ = (-2.0 * theta.segment(1, d_).array()).exp();
  noise_ = options_.fit_noise ? std::exp(theta[d_ + 1]) : options_.noise;
}

Vec Gp::LengthScales() const { return theta_.segment(1, d_).array().exp(); }

double Gp::LogMarginalLikelihood(const Vec& theta, Vec* grad) {
  ADVSHIELD_CHECK(theta.size() == NumHyper() && n_ >= 1);
  const double amp = std::exp(theta[0]);
  const double noise = options_.fit_noise ? std::exp(theta[d_ + 1]) : options_.noise;
  w_gl_ = (-2.0 * theta.segment(1, d_).array()).exp();  // 1 / l^2, reused below
  const int pairs = static_cast<int>(pair_a_.size());

  // Squared scaled distances of all pairs, then the correlations m and h = -m'/r.
  w_r2_.noalias() = pair_sq_ * w_gl_;
  ProfileArrays(options_.kernel, w_r2_.array(), w_m_.array(), w_h_.array(), w_g_.array());
  w_k_.diagonal().setConstant(amp + noise + options_.alpha);
  for (int p = 0; p < pairs; ++p) w_k_(pair_a_[p], pair_b_[p]) = amp * w_m_[p];
  w_llt_.compute(w_k_);  // reads the lower triangle only
  if (w_llt_.info() != Eigen::Success) {
    if (grad) grad->setZero(NumHyper());
    return -std::numeric_limits<double>::infinity();
  }
  w_alpha_ = w_llt_.solve(y_);
  const auto& l = w_llt_.matrixLLT();
  const double log_det_half = l.diagonal().array().log().sum();
  const double lml = -0.5 * y_.dot(w_alpha_) - log_det_half - 0.5 * n_ * kLog2Pi;
  if (!grad) return lml;

  // d lml / d theta_k = 0.5 tr((alpha alpha^T - K^-1) dK/dtheta_k).
  // K^-1 = L^-T L^-1; only its lower triangle is needed: Kinv_ab = sum_{k >= a} Linv_ka Linv_kb (a >= b).
  InvertLowerTransposed(l, &w_dinv_, &w_linv_);  // w_linv_ = L^-T
  w_kinv_.setZero();
  w_kinv_.selfadjointView<Eigen::Lower>().rankUpdate(w_linv_);
  grad->resize(NumHyper());
  double diag_w = 0.0;
  for (int a = 0; a < n_; ++a) diag_w += w_alpha_[a] * w_alpha_[a] - w_kinv_(a, a);
  double pair_wm = 0.0;
  for (int p = 0; p < pairs; ++p) {
    const int a = pair_a_[p], b = pair_b_[p];
    const double wab = w_alpha_[a] * w_alpha_[b] - w_kinv_(a, b);
    pair_wm += wab * w_m_[p];
    w_g_[p] = wab * w_h_[p];
  }
  (*grad)[0] = amp * (0.5 * diag_w + pair_wm);
  // dK_ab / d log l_j = c h(r) (u_aj - u_bj)^2 / l_j^2; each pair appears twice in the trace.
  if (pairs > 0) {
    const Vec gl = pair_sq_.transpose() * w_g_;
    for (int j = 0; j < d_; ++j) (*grad)[1 + j] = amp * w_gl_[j] * gl[j];
  } else {
    grad->segment(1, d_).setZero();
  }
  if (options_.fit_noise) (*grad)[d_ + 1] = 0.5 * noise * diag_w;
  return lml;
}

namespace {

// scipy L-BFGS-B's stopping test: max_i |projected gradient_i| <= pgtol.
double ProjectedGradientNorm(unsigned n, const double* x, const double* g, const double* lo, const double* hi) {
  double m = 0.0;
  for (unsigned i = 0; i < n; ++i) {
    const double gi = g[i] < 0.0 ? std::max(x[i] - hi[i], g[i]) : std::min(x[i] - lo[i], g[i]);
    m = std::max(m, std::abs(gi));
  }
  return m;
}

struct FitContext {
  Gp* gp;
  nlopt_opt opt;
  const double* lo;
  const double* hi;
  double pgtol;
  Vec theta;
  Vec grad;
  Vec best_theta;
  double best = -std::numeric_limits<double>::infinity();
  int evaluations = 0;
  double run_best = -std::numeric_limits<double>::infinity();  // best of the current L-BFGS run
};

double NegLml(unsigned n, const double* x, double* grad, void* data) {
  auto* c = static_cast<FitContext*>(data);
  c->theta = Eigen::Map<const Vec>(x, n);
  const double lml = c->gp->LogMarginalLikelihood(c->theta, grad ? &c->grad : nullptr);
  ++c->evaluations;
  if (!std::isfinite(lml)) {
    if (grad) std::fill(grad, grad + n, 0.0);
    return 1e30;
  }
  // scipy's projected-gradient test applies to its iterates, not to line-search trials: test
  // only points that improve on the best seen in this run (the start always does).
  const bool iterate = lml > c->run_best;
  c->run_best = std::max(c->run_best, lml);
  if (lml > c->best) {
    c->best = lml;
    c->best_theta = c->theta;
  }
  if (grad) {
    for (unsigned i = 0; i < n; ++i) grad[i] = -c->grad[i];
    if (iterate && ProjectedGradientNorm(n, x, grad, c->lo, c->hi) <= c->pgtol) nlopt_force_stop(c->opt);
  }
  return -lml;
}

}  // namespace

double Gp::Fit(const std::vector<Vec>& starts, int* evaluations) {
  ADVSHIELD_CHECK(n_ >= 1 && !starts.empty());
  const int p = NumHyper();
  NloptPtr opt(nlopt_create(NLOPT_LD_LBFGS, static_cast<unsigned>(p)));
  nlopt_set_lower_bounds(opt.get(), lower_.data());
  nlopt_set_upper_bounds(opt.get(), upper_.data());
  nlopt_set_maxeval(opt.get(), options_.fit_maxeval);
  nlopt_set_ftol_rel(opt.get(), options_.fit_ftol_rel);
  nlopt_set_vector_storage(opt.get(), 10);
  FitContext ctx{this,
                 opt.get(),
                 lower_.data(),
                 upper_.data(),
                 options_.fit_pgtol,
                 Vec(p),
                 Vec(p),
                 Vec(),
                 -std::numeric_limits<double>::infinity(),
                 0};
  nlopt_set_min_objective(opt.get(), NegLml, &ctx);
  Vec x(p);
  for (const Vec& s : starts) {
    ADVSHIELD_CHECK(s.size() == p);
    x = s.cwiseMax(lower_).cwiseMin(upper_);
    ctx.run_best = -std::numeric_limits<double>::infinity();
    double f = 0.0;
    nlopt_optimize(opt.get(), x.data(), &f);  // failures leave ctx.best from the evaluations seen
  }
  if (evaluations) *evaluations = ctx.evaluations;
  SetTheta(ctx.best_theta.size() == p ? ctx.best_theta : DefaultTheta());
  return ctx.best;
}

bool Gp::SetTheta(const Vec& theta) {
  ADVSHIELD_CHECK(theta.size() == NumHyper());
  theta_ = theta.cwiseMax(lower_).cwiseMin(upper_);
  Unpack(theta_);
  return ComputePosterior();
}

bool Gp::ComputePosterior() {
  Mat k(n_, n_);
  for (int b = 0; b < n_; ++b) {
    for (int a = b; a < n_; ++a) {
      k(a, b) =
          KernelValue(std::span<const double>(u_.col(a).data(), d_), std::span<const double>(u_.col(b).data(), d_));
    }
  }
  double jitter = noise_ + options_.alpha;
  bool clean = true;
  for (int attempt = 0; attempt < 20; ++attempt) {
    Mat kj = k;
    kj.diagonal().array() += jitter;
    llt_.compute(kj);
    if (llt_.info() == Eigen::Success) break;
    clean = false;
    jitter = std::max(jitter * 10.0, 1e-10 * amp_);
  }
  ADVSHIELD_CHECK(llt_.info() == Eigen::Success, "GP kernel matrix is not positive definite after jitter");
  jitter_ = jitter;
  alpha_ = llt_.solve(y_);
  linv_ = Mat::Identity(n_, n_);
  llt_.matrixL().solveInPlace(linv_);
  return clean;
}

double Gp::KernelValue(std::span<const double> u, std::span<const double> v, double* grad_u) const {
  double r2 = 0.0;
  for (int j = 0; j < d_; ++j) r2 += (u[j] - v[j]) * (u[j] - v[j]) * inv_l2_[j];
  double m = 0.0, h = 0.0;
  KernelProfile(options_.kernel, std::sqrt(r2), &m, &h);
  if (grad_u) {
    for (int j = 0; j < d_; ++j) grad_u[j] = -amp_ * h * (u[j] - v[j]) * inv_l2_[j];
  }
  return amp_ * m;
}

void Gp::Predict(std::span<const double> u, double* mu, double* sigma, double* dmu, double* dsigma) {
  const bool grads = dmu != nullptr || dsigma != nullptr;
  for (int i = 0; i < n_; ++i) {
    double r2 = 0.0;
    for (int j = 0; j < d_; ++j) r2 += (u[j] - u_(j, i)) * (u[j] - u_(j, i)) * inv_l2_[j];
    double m = 0.0, h = 0.0;
    KernelProfile(options_.kernel, std::sqrt(r2), &m, &h);
    p_k_[i] = amp_ * m;
    if (grads) {
      for (int j = 0; j < d_; ++j) p_dk_(i, j) = -amp_ * h * (u[j] - u_(j, i)) * inv_l2_[j];
    }
  }
  *mu = y_mean_ + y_std_ * p_k_.dot(alpha_);
  // k^T K^-1 k as |L^-1 k|^2 (as in PredictBlock): with c near 1000 and close points, the
  // explicit-inverse form loses the small difference c - k^T K^-1 k to cancellation.
  p_tmp_.noalias() = linv_.triangularView<Eigen::Lower>() * p_k_;
  const double var = amp_ - p_tmp_.squaredNorm();
  if (grads) p_q_.noalias() = linv_.transpose().triangularView<Eigen::Upper>() * p_tmp_;  // K^-1 k
  const double sd = var > 0.0 ? std::sqrt(var) : 0.0;
  *sigma = y_std_ * sd;
  if (!grads) return;
  for (int j = 0; j < d_; ++j) {
    if (dmu) dmu[j] = y_std_ * p_dk_.col(j).dot(alpha_);
    if (dsigma) dsigma[j] = sd > 0.0 ? -y_std_ * p_dk_.col(j).dot(p_q_) / sd : 0.0;
  }
}

void Gp::PredictBlock(const Eigen::Ref<const Mat>& c, Eigen::Ref<Vec> mu, Eigen::Ref<Vec> sigma) {
  PredictMeanBlock(c, mu, sigma);
  ExactSigma(b_rows_, nullptr, sigma);
}

void Gp::PredictMeanBlock(const Eigen::Ref<const Mat>& c, Eigen::Ref<Vec> mu, Eigen::Ref<Vec> sigma_upper) {
  const Eigen::Index rows = c.rows();
  ADVSHIELD_CHECK(c.cols() == d_ && mu.size() >= rows && sigma_upper.size() >= rows);
  if (b_k_.rows() < rows) {
    b_k_.resize(rows, n_);
    b_tmp_.resize(rows, n_);
    b_sel_.resize(rows, n_);
    b_quad_.resize(rows);
  }
  b_rows_ = rows;
  auto k = b_k_.topRows(rows);
  auto tmp = b_tmp_.topRows(rows);
  // Squared scaled distances, one training point per column (contiguous over candidates).
  for (int i = 0; i < n_; ++i) {
    auto col = k.col(i).array();
    col = (c.col(0).array() - u_(0, i)).square() * inv_l2_[0];
    for (int j = 1; j < d_; ++j) col += (c.col(j).array() - u_(j, i)).square() * inv_l2_[j];
  }
  ProfileInPlace(options_.kernel, amp_, k.array(), tmp.array());
  mu.head(rows).noalias() = k * alpha_;
  mu.head(rows).array() = y_mean_ + y_std_ * mu.head(rows).array();
  // Given training point i alone: var = c - k_i^2 / (c + jitter); the largest k_i^2 is tightest.
  const double inv_diag = 1.0 / (amp_ + jitter_);
  sigma_upper.head(rows).array() = y_std_ * (amp_ - k.array().square().rowwise().maxCoeff() * inv_diag).max(0.0).sqrt();
}

void Gp::ExactSigmaRows(std::span<const int> rows, Eigen::Ref<Vec> sigma) {
  ExactSigma(static_cast<Eigen::Index>(rows.size()), rows.data(), sigma);
}

void Gp::ExactSigma(Eigen::Index m, const int* rows, Eigen::Ref<Vec> sigma) {
  ADVSHIELD_CHECK(sigma.size() >= b_rows_ && m <= b_rows_);
  // k^T K^-1 k = |L^-1 k|^2: one triangular product (half the flops of k K^-1).
  if (m == 0) return;
  // Above half the block, the whole block's product is cheaper than gathering the rows.
  const bool dense = rows == nullptr || 2 * m > b_rows_;
  const Eigen::Index p = dense ? b_rows_ : m;
  auto tmp = b_tmp_.topRows(p);
  if (dense) {
    tmp.noalias() = b_k_.topRows(p) * linv_.transpose().triangularView<Eigen::Upper>();
  } else {
    // Gather column by column: the rows of these column-major buffers are far apart in memory.
    auto sel = b_sel_.topRows(m);
    for (int i = 0; i < n_; ++i) {
      const double* from = b_k_.col(i).data();
      double* to = sel.col(i).data();
      for (Eigen::Index r = 0; r < m; ++r) to[r] = from[rows[r]];
    }
    tmp.noalias() = sel * linv_.transpose().triangularView<Eigen::Upper>();
  }
  auto quad = b_quad_.head(p);
  quad = tmp.array().square().rowwise().sum();
  for (Eigen::Index r = 0; r < m; ++r) {
    const Eigen::Index row = rows == nullptr ? r : rows[r];
    sigma[row] = y_std_ * std::sqrt(std::max(amp_ - quad[dense ? row : r], 0.0));
  }
}

}  // namespace advshield::bo
