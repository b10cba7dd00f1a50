#!/usr/bin/python3
"""Reference numbers for tests/bo/gp_test.cc, computed with scikit-learn's GaussianProcessRegressor
(the model skopt's gp_minimize uses: ConstantKernel * Matern(nu=2.5, ARD) + WhiteKernel, alpha=1e-10,
normalize_y=True). Run: /usr/bin/python3 scripts/bo_gp_reference.py  and paste the output into the test.
The data are deterministic closed-form values so the C++ test can rebuild them exactly."""
import math
import numpy as np
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

n, d = 8, 3
X = np.array([[(math.sin(1.7 * i + 0.9 * j + 0.3) + 1.0) / 2.0 for j in range(d)] for i in range(n)])
y = np.array([math.cos(3.0 * X[i, 0]) + X[i, 1] ** 2 - 0.5 * X[i, 2] + 0.1 * i for i in range(n)])

def model(c, ls, noise, fixed_noise=False):
    white = WhiteKernel(noise, noise_level_bounds="fixed") if fixed_noise else WhiteKernel(noise, (1e-5, 1e5))
    k = ConstantKernel(c, (0.01, 1000.0)) * Matern(ls, [(0.01, 100.0)] * d, nu=2.5) + white
    return GaussianProcessRegressor(k, alpha=1e-10, normalize_y=True, optimizer=None)

print("// X (n x d) rows:", X.tolist())
print("// y:", y.tolist())
theta = np.log(np.array([2.5, 0.3, 0.7, 1.9, 0.01]))
g = model(1.0, [1.0] * d, 1.0).fit(X, y)
lml, grad = g.log_marginal_likelihood(theta, eval_gradient=True)
print("theta", theta.tolist())
print("lml %.17g" % lml)
print("grad", ["%.17g" % v for v in grad])

# Fixed-noise model (noise=1e-10 fixed), theta has d+1 entries.
theta_f = np.log(np.array([0.8, 0.4, 0.25, 1.3]))
gf = model(1.0, [1.0] * d, 1e-10, fixed_noise=True).fit(X, y)
lml_f, grad_f = gf.log_marginal_likelihood(theta_f, eval_gradient=True)
print("theta_fixed", theta_f.tolist())
print("lml_fixed %.17g" % lml_f)
print("grad_fixed", ["%.17g" % v for v in grad_f])

# skopt-style prediction: fit at fixed hyper-parameters, then zero the white noise in kernel_.
gp = model(2.5, [0.3, 0.7, 1.9], 0.01)
gp.fit(X, y)
gp.kernel_.k2.noise_level = 0.0
Xs = np.array([[0.1, 0.2, 0.3], [0.5, 0.5, 0.5], [0.9, 0.05, 0.7]])
mu, sd = gp.predict(Xs, return_std=True)
print("pred_mu", ["%.17g" % v for v in mu])
print("pred_sd", ["%.17g" % v for v in sd])

# A full fit from the default start only (n_restarts_optimizer=0), as in skopt's first L-BFGS run.
gfit = GaussianProcessRegressor(
    ConstantKernel(1.0, (0.01, 1000.0)) * Matern([1.0] * d, [(0.01, 100.0)] * d, nu=2.5) + WhiteKernel(1.0, (1e-5, 1e5)),
    alpha=1e-10, normalize_y=True, n_restarts_optimizer=0).fit(X, y)
print("fit_lml %.17g" % gfit.log_marginal_likelihood_value_)
print("fit_theta", ["%.17g" % v for v in gfit.kernel_.theta])
