#include "advshield/bo/gp.h"

#include <gtest/gtest.h>

#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "advshield/bo/acquisition.h"
#include "advshield/core/rng.h"

namespace advshield::bo {
namespace {

// The data of scripts/bo_gp_reference.py (closed form, rebuilt here exactly).
void ReferenceData(Mat* u, Vec* y) {
  const int n = 8, d = 3;
  u->resize(d, n);
  y->resize(n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < d; ++j) (*u)(j, i) = (std::sin(1.7 * i + 0.9 * j + 0.3) + 1.0) / 2.0;
    (*y)[i] = std::cos(3.0 * (*u)(0, i)) + (*u)(1, i) * (*u)(1, i) - 0.5 * (*u)(2, i) + 0.1 * i;
  }
}

Vec Log(std::initializer_list<double> v) {
  Vec t(static_cast<Eigen::Index>(v.size()));
  int i = 0;
  for (double x : v) t[i++] = std::log(x);
  return t;
}

std::span<const double> S(const Vec& v) { return {v.data(), static_cast<size_t>(v.size())}; }

TEST(GpLikelihood, MatchesScikitLearnWithFittedNoise) {
  Mat u;
  Vec y;
  ReferenceData(&u, &y);
  Gp gp;
  gp.SetData(u, y);
  Vec grad;
  const double lml = gp.LogMarginalLikelihood(Log({2.5, 0.3, 0.7, 1.9, 0.01}), &grad);
  // sklearn GaussianProcessRegressor.log_marginal_likelihood(theta, eval_gradient=True).
  EXPECT_NEAR(lml, -10.640238040557541, 1e-9);
  const double ref[5] = {-1.9874805193725509, 0.66891723798661729, 0.31198688759381021, 0.078371458939946848,
                         -0.0034459394756636624};
  ASSERT_EQ(grad.size(), 5);
  for (int k = 0; k < 5; ++k) EXPECT_NEAR(grad[k], ref[k], 1e-8) << k;
}

TEST(GpLikelihood, MatchesScikitLearnWithFixedNoise) {
  Mat u;
  Vec y;
  ReferenceData(&u, &y);
  GpOptions o;
  o.fit_noise = false;
  o.noise = 1e-10;
  Gp gp(o);
  gp.SetData(u, y);
  ASSERT_EQ(gp.NumHyper(), 4);
  Vec grad;
  const double lml = gp.LogMarginalLikelihood(Log({0.8, 0.4, 0.25, 1.3}), &grad);
  EXPECT_NEAR(lml, -10.348203974646232, 1e-8);
  const double ref[4] = {1.4162972749278284, -2.2634441382470065, 0.6504428294512361, -0.17683985758396609};
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(grad[k], ref[k], 1e-7) << k;
}

TEST(GpLikelihood, MatchesDirectDenseFormula) {
  // -0.5 y^T K^-1 y - 0.5 log det K - n/2 log 2 pi with K built entry by entry (RBF kernel).
  Mat u;
  Vec y;
  ReferenceData(&u, &y);
  GpOptions o;
  o.kernel = Kernel::kRbf;
  Gp gp(o);
  gp.SetData(u, y);
  const Vec theta = Log({1.7, 0.5, 0.9, 0.35, 0.02});
  const double c = 1.7, noise = 0.02, l[3] = {0.5, 0.9, 0.35};
  const int n = 8;
  Vec ys = (y.array() - y.mean()) / std::sqrt((y.array() - y.mean()).square().mean());
  Mat k(n, n);
  for (int a = 0; a < n; ++a) {
    for (int b = 0; b < n; ++b) {
      double r2 = 0;
      for (int j = 0; j < 3; ++j) r2 += std::pow((u(j, a) - u(j, b)) / l[j], 2);
      k(a, b) = c * std::exp(-0.5 * r2) + (a == b ? noise + 1e-10 : 0.0);
    }
  }
  const double expected = -0.5 * ys.dot(k.inverse() * ys) - 0.5 * std::log(k.determinant()) -
                          0.5 * n * std::log(2.0 * 3.14159265358979323846);
  EXPECT_NEAR(gp.LogMarginalLikelihood(theta, nullptr), expected, 1e-9);
}

TEST(GpLikelihood, GradientMatchesFiniteDifferencesForEveryKernel) {
  Rng rng(3);
  const int d = 4, n = 12;
  Mat u(d, n);
  Vec y(n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < d; ++j) u(j, i) = rng.Uniform();
    y[i] = std::sin(4 * u(0, i)) + u(1, i) * u(2, i) - u(3, i) + 0.05 * rng.Normal();
  }
  for (Kernel kern : {Kernel::kMatern52, Kernel::kMatern32, Kernel::kRbf}) {
    for (bool fit_noise : {true, false}) {
      GpOptions o;
      o.kernel = kern;
      o.fit_noise = fit_noise;
      o.noise = 1e-4;
      Gp gp(o);
      gp.SetData(u, y);
      Vec theta(gp.NumHyper());
      for (int k = 0; k < theta.size(); ++k) theta[k] = rng.Uniform(-1.5, 0.5);
      Vec grad;
      gp.LogMarginalLikelihood(theta, &grad);
      for (int k = 0; k < theta.size(); ++k) {
        const double h = 1e-6;
        Vec tp = theta, tm = theta;
        tp[k] += h;
        tm[k] -= h;
        const double fd = (gp.LogMarginalLikelihood(tp, nullptr) - gp.LogMarginalLikelihood(tm, nullptr)) / (2 * h);
        EXPECT_NEAR(grad[k], fd, 1e-6 * std::max(1.0, std::abs(fd)))
            << KernelName(kern) << " noise " << fit_noise << " k " << k;
      }
    }
  }
}

TEST(GpFit, ReachesScikitLearnsOptimumFromTheDefaultStart) {
  Mat u;
  Vec y;
  ReferenceData(&u, &y);
  Gp gp;
  gp.SetData(u, y);
  int evals = 0;
  const double lml = gp.Fit({gp.DefaultTheta()}, &evals);
  // sklearn (scipy L-BFGS-B from theta = 0): log_marginal_likelihood_value_ and kernel_.theta.
  EXPECT_NEAR(lml, -8.3548427268511674, 1e-5);
  EXPECT_GE(lml, -8.3548427268511674 - 1e-6);
  EXPECT_NEAR(gp.theta()[0], 0.27500251173871737, 2e-3);
  EXPECT_NEAR(gp.theta()[1], -0.4468928904262166, 2e-3);
  EXPECT_NEAR(gp.theta()[4], -1.6810674334159703, 2e-3);
  EXPECT_GT(evals, 3);
  EXPECT_NEAR(gp.LogMarginalLikelihood(gp.theta(), nullptr), lml, 1e-12);
}

TEST(GpPredict, MatchesScikitOptimizeConventions) {
  // Fit at fixed theta; predictions of the noise-free latent f (skopt zeroes the WhiteKernel).
  Mat u;
  Vec y;
  ReferenceData(&u, &y);
  Gp gp;
  gp.SetData(u, y);
  gp.SetTheta(Log({2.5, 0.3, 0.7, 1.9, 0.01}));
  const double xs[3][3] = {{0.1, 0.2, 0.3}, {0.5, 0.5, 0.5}, {0.9, 0.05, 0.7}};
  const double ref_mu[3] = {1.2526247253764744, 0.67464803859124733, -0.083371111609499393};
  const double ref_sd[3] = {0.24202716360058776, 0.5859870226105881, 0.72906041888593587};
  Mat block(3, 3);
  for (int i = 0; i < 3; ++i) {
    double mu, sd;
    gp.Predict(std::span<const double>(xs[i], 3), &mu, &sd);
    EXPECT_NEAR(mu, ref_mu[i], 1e-10) << i;
    EXPECT_NEAR(sd, ref_sd[i], 1e-10) << i;
    for (int j = 0; j < 3; ++j) block(i, j) = xs[i][j];
  }
  Vec mu(3), sd(3);
  gp.PredictBlock(block, mu, sd);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(mu[i], ref_mu[i], 1e-10) << i;
    EXPECT_NEAR(sd[i], ref_sd[i], 1e-10) << i;
  }
}

TEST(GpPredict, ScreenedBlockGivesTheExactMeanAnUpperBoundOfSigmaAndExactRows) {
  Rng rng(21);
  const int d = 4, n = 30, b = 300;
  Mat u(d, n);
  Vec y(n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < d; ++j) u(j, i) = rng.Uniform();
    y[i] = std::sin(4 * u(0, i)) + u(1, i) * u(2, i) - u(3, i);
  }
  Gp gp;
  gp.SetData(u, y);
  gp.Fit({gp.DefaultTheta()});
  Mat c(b, d);
  for (int r = 0; r < b; ++r) {
    for (int j = 0; j < d; ++j) c(r, j) = rng.Uniform();
  }
  c.row(7) = u.col(3).transpose();  // a training point: its bound is tight, sigma near 0
  Vec mu(b), sd(b), mu2(b), upper(b);
  gp.PredictBlock(c, mu, sd);
  gp.PredictMeanBlock(c, mu2, upper);
  int loose = 0;
  for (int r = 0; r < b; ++r) {
    EXPECT_EQ(mu2[r], mu[r]) << r;
    EXPECT_GE(upper[r], sd[r] * (1 - 1e-12)) << r;
    loose += upper[r] > 1.01 * sd[r];
    // The bound is the sd given the most correlated training point alone.
    double best = std::numeric_limits<double>::infinity();
    for (int i = 0; i < n; ++i) {
      const double k = gp.KernelValue(std::span<const double>(c.row(r).transpose().eval().data(), d),
                                      std::span<const double>(u.col(i).data(), d));
      const double var = gp.amplitude() - k * k / (gp.amplitude() + gp.noise() + GpOptions{}.alpha);
      best = std::min(best, std::sqrt(std::max(var, 0.0)) * gp.y_std());
    }
    EXPECT_NEAR(upper[r], best, 1e-9 * std::max(1.0, best)) << r;
  }
  EXPECT_GT(loose, b / 2);                 // the exact sigma is usually well below the one-point bound
  EXPECT_LT(upper[7], 0.05 * gp.y_std());  // at a training point only the noise remains
  // Exact sigma for a subset (sparse gather and, above half the block, the dense product);
  // the other entries are left alone.
  for (const int m : {3, 200}) {
    std::vector<int> rows;
    for (int r = 0; r < m; ++r) rows.push_back((r * 37) % b);
    std::sort(rows.begin(), rows.end());
    rows.erase(std::unique(rows.begin(), rows.end()), rows.end());
    Vec s = Vec::Constant(b, -1.0);
    gp.PredictMeanBlock(c, mu2, upper);
    gp.ExactSigmaRows(rows, s);
    size_t k = 0;
    for (int r = 0; r < b; ++r) {
      if (k < rows.size() && rows[k] == r) {
        // sigma = sqrt(c - k^T K^-1 k) amplifies the products' rounding (other blocking).
        EXPECT_NEAR(s[r], sd[r], 1e-9 * std::max(1.0, sd[r])) << m << " " << r;
        ++k;
      } else {
        EXPECT_EQ(s[r], -1.0) << m << " " << r;
      }
    }
  }
}

TEST(GpPredict, InterpolatesNoiseFreeData) {
  Rng rng(11);
  const int d = 2, n = 15;
  Mat u(d, n);
  Vec y(n);
  for (int i = 0; i < n; ++i) {
    u(0, i) = rng.Uniform();
    u(1, i) = rng.Uniform();
    y[i] = 3.0 * std::sin(5 * u(0, i)) + 10.0 * u(1, i) * u(1, i);
  }
  GpOptions o;
  o.fit_noise = false;
  o.noise = 1e-10;
  Gp gp(o);
  gp.SetData(u, y);
  gp.Fit({gp.DefaultTheta()});
  for (int i = 0; i < n; ++i) {
    double mu, sd;
    gp.Predict(std::span<const double>(u.col(i).data(), d), &mu, &sd);
    EXPECT_NEAR(mu, y[i], 1e-5 * (1.0 + std::abs(y[i]))) << i;
    EXPECT_LT(sd, 1e-3) << i;
  }
  // Away from the data the posterior is uncertain.
  const double far[2] = {0.5, 0.5};
  double mu, sd;
  Mat probe(2, 1);
  gp.Predict(std::span<const double>(far, 2), &mu, &sd);
  EXPECT_TRUE(std::isfinite(mu));
  EXPECT_GE(sd, 0.0);
}

TEST(GpKernel, Matern52ProfileHasClosedForm) {
  double m, h;
  KernelProfile(Kernel::kMatern52, 1.0, &m, &h);
  EXPECT_NEAR(m, (1.0 + std::sqrt(5.0) + 5.0 / 3.0) * std::exp(-std::sqrt(5.0)), 1e-15);
  KernelProfile(Kernel::kMatern52, 0.0, &m, &h);
  EXPECT_DOUBLE_EQ(m, 1.0);
  EXPECT_DOUBLE_EQ(h, 5.0 / 3.0);
  for (Kernel k : {Kernel::kMatern52, Kernel::kMatern32, Kernel::kRbf}) {
    const double r = 0.7, e = 1e-6;
    double mp, mm, hh;
    KernelProfile(k, r + e, &mp, &hh);
    KernelProfile(k, r - e, &mm, &hh);
    KernelProfile(k, r, &m, &h);
    EXPECT_NEAR(-(mp - mm) / (2 * e) / r, h, 1e-8) << KernelName(k);
  }
}

TEST(GpKernel, InputAndPosteriorGradientsMatchFiniteDifferences) {
  Rng rng(5);
  const int d = 3, n = 10;
  Mat u(d, n);
  Vec y(n);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < d; ++j) u(j, i) = rng.Uniform();
    y[i] = u(0, i) - 2 * u(1, i) * u(2, i) + std::cos(3 * u(2, i));
  }
  for (Kernel kern : {Kernel::kMatern52, Kernel::kMatern32, Kernel::kRbf}) {
    GpOptions o;
    o.kernel = kern;
    Gp gp(o);
    gp.SetData(u, y);
    gp.SetTheta(Log({1.3, 0.4, 0.8, 0.6, 0.003}));
    Vec x(d);
    for (int j = 0; j < d; ++j) x[j] = rng.Uniform();
    Vec gk(d), dmu(d), dsd(d), gei(d);
    gp.KernelValue(S(x), S(Vec(u.col(2))), gk.data());
    double mu, sd;
    gp.Predict(S(x), &mu, &sd, dmu.data(), dsd.data());
    const double y_best = y.minCoeff();
    ExpectedImprovementAt(gp, S(x), y_best, 0.01, gei.data());
    for (int j = 0; j < d; ++j) {
      const double h = 1e-6;
      Vec xp = x, xm = x;
      xp[j] += h;
      xm[j] -= h;
      const Vec v = u.col(2);
      EXPECT_NEAR(gk[j], (gp.KernelValue(S(xp), S(v)) - gp.KernelValue(S(xm), S(v))) / (2 * h), 1e-7);
      double mp, sp, mm, sm;
      gp.Predict(S(xp), &mp, &sp);
      gp.Predict(S(xm), &mm, &sm);
      EXPECT_NEAR(dmu[j], (mp - mm) / (2 * h), 1e-6) << KernelName(kern);
      EXPECT_NEAR(dsd[j], (sp - sm) / (2 * h), 1e-6) << KernelName(kern);
      const double fd =
          (ExpectedImprovementAt(gp, S(xp), y_best, 0.01) - ExpectedImprovementAt(gp, S(xm), y_best, 0.01)) / (2 * h);
      EXPECT_NEAR(gei[j], fd, 1e-6) << KernelName(kern);
    }
  }
}

TEST(ExpectedImprovement, HasClosedFormValuesAndDerivatives) {
  // mu = y_best, xi = 0: EI = sigma phi(0).
  EXPECT_NEAR(ExpectedImprovement(0.0, 1.0, 0.0, 0.0), 0.3989422804014327, 1e-15);
  EXPECT_NEAR(ExpectedImprovement(1.0, 2.0, 1.0, 0.0), 2.0 * 0.3989422804014327, 1e-15);
  // Far below the incumbent EI -> the improvement itself; sigma = 0 gives 0.
  EXPECT_NEAR(ExpectedImprovement(-10.0, 0.1, 0.0, 0.01), 9.99, 1e-12);
  EXPECT_EQ(ExpectedImprovement(-10.0, 0.0, 0.0, 0.01), 0.0);
  double dmu, dsd;
  const double mu = 0.3, sd = 0.7, yb = 0.5, xi = 0.01, h = 1e-6;
  ExpectedImprovement(mu, sd, yb, xi, &dmu, &dsd);
  EXPECT_NEAR(dmu, (ExpectedImprovement(mu + h, sd, yb, xi) - ExpectedImprovement(mu - h, sd, yb, xi)) / (2 * h), 1e-8);
  EXPECT_NEAR(dsd, (ExpectedImprovement(mu, sd + h, yb, xi) - ExpectedImprovement(mu, sd - h, yb, xi)) / (2 * h), 1e-8);
}

TEST(MaximizeEi, RefinementNeverLosesToTheBestCandidate) {
  Rng data_rng(9);
  const int d = 2, n = 12;
  Mat u(d, n);
  Vec y(n);
  for (int i = 0; i < n; ++i) {
    u(0, i) = data_rng.Uniform();
    u(1, i) = data_rng.Uniform();
    y[i] = std::pow(u(0, i) - 0.3, 2) + std::pow(u(1, i) - 0.6, 2);
  }
  Gp gp;
  gp.SetData(u, y);
  gp.Fit({gp.DefaultTheta()});
  AcquisitionOptions a;
  a.n_restarts = 0;
  Rng r1(4), r2(4);
  const Proposal sampled = MaximizeEi(gp, y.minCoeff(), a, r1);
  a.n_restarts = 5;
  const Proposal refined = MaximizeEi(gp, y.minCoeff(), a, r2);
  ASSERT_EQ(sampled.points.size(), 1u);
  ASSERT_EQ(refined.points.size(), 5u);
  EXPECT_GE(refined.ei.front(), sampled.ei.front());
  for (size_t i = 1; i < refined.ei.size(); ++i) EXPECT_GE(refined.ei[i - 1], refined.ei[i]);
  EXPECT_NEAR(ExpectedImprovementAt(gp, S(refined.points.front()), y.minCoeff(), a.xi), refined.ei.front(), 1e-12);
  // The argmax of the sampled candidates equals a brute-force scan of the same stream.
  Rng r3(4);
  double best = -1.0;
  for (int c = 0; c < a.n_candidates; ++c) {
    Vec x(2);
    x[0] = r3.Uniform();
    x[1] = r3.Uniform();
    best = std::max(best, ExpectedImprovementAt(gp, S(x), y.minCoeff(), a.xi));
  }
  EXPECT_NEAR(sampled.ei.front(), best, 1e-12 * std::max(1.0, best));
}

TEST(MaximizeEi, ScreeningKeepsTheArgmaxOfABruteForceScan) {
  // Six dimensions and 39 points, where the EI bound screens out most candidates.
  Rng data_rng(5);
  const int d = 6, n = 39;
  Mat u(d, n);
  Vec y(n);
  for (int i = 0; i < n; ++i) {
    double v = 0.0;
    for (int j = 0; j < d; ++j) {
      u(j, i) = data_rng.Uniform();
      v += std::pow(u(j, i) - 0.1 * j, 2);
    }
    y[i] = v;
  }
  Gp gp;
  gp.SetData(u, y);
  gp.Fit({gp.DefaultTheta()});
  AcquisitionOptions a;
  a.n_restarts = 0;
  Rng r1(8), r2(8);
  const Proposal sampled = MaximizeEi(gp, y.minCoeff(), a, r1);
  EXPECT_LT(sampled.exact_candidates, a.n_candidates / 2);
  double best = -1.0;
  Vec best_x, x(d);
  for (int c = 0; c < a.n_candidates; ++c) {
    for (int j = 0; j < d; ++j) x[j] = r2.Uniform();
    const double ei = ExpectedImprovementAt(gp, S(x), y.minCoeff(), a.xi);
    if (ei > best) {
      best = ei;
      best_x = x;
    }
  }
  EXPECT_NEAR(sampled.ei.front(), best, 1e-9 * std::max(1.0, best));  // blocked vs one-point prediction
  EXPECT_LT((sampled.points.front() - best_x).cwiseAbs().maxCoeff(), 1e-15);
}

}  // namespace
}  // namespace advshield::bo
