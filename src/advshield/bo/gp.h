// Gaussian-process regression as scikit-optimize's gp_minimize uses it (docs/bo.md "Algorithm"):
// an ARD stationary kernel times a constant amplitude, plus white noise, on inputs in [0,1]^d,
// with y standardised and hyper-parameters fitted by type-II maximum likelihood over their logs.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <span>
#include <string_view>
#include <vector>

#include "advshield/core/types.h"

namespace advshield::bo {

/// Stationary correlation function of the scaled distance r = ||(u - u') / l||.
enum class Kernel {
  kMatern52,  ///< (1 + sqrt5 r + 5 r^2 / 3) exp(-sqrt5 r), skopt's default (nu = 2.5).
  kMatern32,  ///< (1 + sqrt3 r) exp(-sqrt3 r).
  kRbf,       ///< exp(-r^2 / 2).
};

/// "matern52", "matern32" or "rbf".
const char* KernelName(Kernel kernel);
/// Inverse of KernelName; throws InputError naming the text and the accepted names.
Kernel ParseKernel(std::string_view name);

/// Correlation m(r) and h(r) = -m'(r) / r (finite at r = 0) of `kernel` at scaled distance r >= 0.
void KernelProfile(Kernel kernel, double r, double* m, double* h);

/// Model settings; the defaults are skopt's cook_estimator("GP", noise="gaussian").
struct GpOptions {
  Kernel kernel = Kernel::kMatern52;
  bool fit_noise = true;        ///< Fit a white-noise level in [noise_low, noise_high]; else use `noise`.
  double noise = 1e-10;         ///< Fixed white-noise variance (standardised y units) when !fit_noise.
  double alpha = 1e-10;         ///< Jitter always added to the diagonal (scikit-learn's alpha).
  double amplitude_low = 0.01;  ///< Bounds of the constant amplitude c (standardised y variance).
  double amplitude_high = 1000.0;
  double length_low = 0.01;  ///< Bounds of every length scale (in normalised [0,1] input units).
  double length_high = 100.0;
  double noise_low = 1e-5;  ///< Bounds of the fitted noise variance.
  double noise_high = 1e5;
  int fit_maxeval = 15000;                      ///< Evaluation cap of each L-BFGS run of the likelihood fit.
  double fit_ftol_rel = 2.220446049250313e-09;  ///< scipy's factr = 1e7 times machine epsilon.
  double fit_pgtol = 1e-5;  ///< Stop when the projected gradient's max-norm is below this (scipy pgtol).
};

/// A GP posterior over d-dimensional inputs u in [0,1]^d.
///
/// Hyper-parameters theta (natural logs): [log c, log l_1 .. log l_d, log noise (only if fit_noise)].
/// Kernel of the training matrix: K = c m(r) + (noise + alpha) I. Predictions are of the noise-free
/// latent function (skopt zeroes the white kernel after fitting) in original y units.
/// Not thread-safe (it keeps work buffers); use one instance per thread.
class Gp {
 public:
  explicit Gp(const GpOptions& options = {});

  /// Sets the training data: u is d x n (column i is point i, in [0,1]^d), y has n finite values.
  /// Standardises y (mean, population std; std 0 -> 1). Keeps the current theta if its size fits.
  void SetData(const Eigen::Ref<const Mat>& u, const Eigen::Ref<const Vec>& y);

  /// Input dimension d (0 before SetData).
  int Dim() const { return d_; }
  /// Number of training points n.
  int Size() const { return n_; }
  /// Number of hyper-parameters, d + 1 or d + 2 (with a fitted noise).
  int NumHyper() const { return d_ + (options_.fit_noise ? 2 : 1); }
  /// Log-bounds of theta for dimension d (size d + 1 or d + 2).
  static void LogBounds(const GpOptions& options, int d, Vec* lower, Vec* upper);
  /// Default starting theta of skopt (c = 1, l = 1, noise = 1): all zeros.
  Vec DefaultTheta() const { return Vec::Zero(NumHyper()); }

  /// Log marginal likelihood of the standardised y at theta, and its gradient w.r.t. theta when
  /// `grad` is non-null (resized to NumHyper()). Returns -inf when K is not positive definite.
  double LogMarginalLikelihood(const Vec& theta, Vec* grad);

  /// Maximises the log marginal likelihood with one bounded L-BFGS run (NLopt LD_LBFGS, stopped by
  /// scipy's tests: relative decrease fit_ftol_rel or projected gradient fit_pgtol) from each
  /// start (clipped to the bounds); keeps the best theta and computes the posterior. Returns the
  /// best log marginal likelihood. `evaluations` (optional) receives the likelihood evaluations.
  double Fit(const std::vector<Vec>& starts, int* evaluations = nullptr);

  /// Sets theta (clipped to the bounds) and computes the posterior. If K is not positive definite,
  /// jitter is added until it is; returns false in that case.
  bool SetTheta(const Vec& theta);
  /// Current theta (natural logs).
  const Vec& theta() const { return theta_; }
  /// Amplitude c of the current theta.
  double amplitude() const { return amp_; }
  /// Length scales of the current theta (size d, normalised input units).
  Vec LengthScales() const;
  /// Noise variance of the current theta (standardised y units), excluding alpha.
  double noise() const { return noise_; }
  /// Mean and population standard deviation used to standardise y.
  double y_mean() const { return y_mean_; }
  double y_std() const { return y_std_; }

  /// Noise-free kernel c m(r) between two inputs at the current theta; `grad_u` (size d, optional)
  /// receives its gradient with respect to u.
  double KernelValue(std::span<const double> u, std::span<const double> v, double* grad_u = nullptr) const;

  /// Posterior mean and standard deviation (original y units) at u (size d). `dmu`, `dsigma`
  /// (size d, optional) receive their gradients w.r.t. u (dsigma is 0 where sigma is 0).
  void Predict(std::span<const double> u, double* mu, double* sigma, double* dmu = nullptr, double* dsigma = nullptr);

  /// Blocked prediction at the rows of c (B x d): mu and sigma (size >= B), original y units.
  /// Allocation-free once the internal buffers have grown to B rows.
  void PredictBlock(const Eigen::Ref<const Mat>& c, Eigen::Ref<Vec> mu, Eigen::Ref<Vec> sigma);

  /// First half of a screened block prediction at the rows of c (B x d): the exact mean mu and
  /// an upper bound of sigma, the posterior sd given only the most correlated training point
  /// (conditioning on more data never raises the variance). Costs O(B n d); the exact sigma of
  /// the rows that matter then comes from ExactSigmaRows at O(n^2) per row.
  void PredictMeanBlock(const Eigen::Ref<const Mat>& c, Eigen::Ref<Vec> mu, Eigen::Ref<Vec> sigma_upper);
  /// Exact sigma (original y units) into sigma[r] for each of the `rows` (indices into the block
  /// of the last PredictMeanBlock, ascending); the other entries of sigma are left alone.
  void ExactSigmaRows(std::span<const int> rows, Eigen::Ref<Vec> sigma);

 private:
  void Unpack(const Vec& theta);
  // Exact sigma of m rows of the last block (rows == nullptr: the first m rows).
  void ExactSigma(Eigen::Index m, const int* rows, Eigen::Ref<Vec> sigma);
  bool ComputePosterior();

  GpOptions options_;
  int d_ = 0;
  int n_ = 0;
  Mat u_;  // d x n inputs
  Vec y_;  // standardised targets
  double y_mean_ = 0.0;
  double y_std_ = 1.0;
  Mat pair_sq_;  // P x d squared coordinate differences of the pairs a > b
  std::vector<int> pair_a_, pair_b_;
  Vec lower_, upper_;

  // Current hyper-parameters and posterior.
  Vec theta_;
  double amp_ = 1.0;
  double noise_ = 1.0;
  Vec inv_l2_;  // 1 / l_j^2
  Eigen::LLT<Mat> llt_;
  Vec alpha_;            // K^-1 y (standardised)
  Mat linv_;             // L^-1 (lower triangular), K = L L^T
  double jitter_ = 0.0;  // diagonal added to K (noise + alpha, raised if K was not positive definite)

  // Work buffers of the likelihood.
  Vec w_r2_, w_m_, w_h_, w_g_, w_alpha_, w_gl_, w_dinv_;
  Mat w_k_, w_linv_, w_kinv_;
  Eigen::LLT<Mat> w_llt_;
  // Work buffers of the predictions.
  Vec p_k_, p_q_, p_tmp_;
  Mat p_dk_;                 // n x d
  Mat b_k_, b_tmp_, b_sel_;  // B x n
  Vec b_quad_;               // B: k^T K^-1 k
  Eigen::Index b_rows_ = 0;  // rows of the last PredictMeanBlock
};

}  // namespace advshield::bo
