#!/usr/bin/python3
"""A Python re-implementation of scikit-optimize's gp_minimize(acq_func="EI") built from the same
parts skopt uses (scikit-learn's GaussianProcessRegressor and scipy's fmin_l_bfgs_b), following
docs/bo.md. skopt itself is not installable on this machine; this
script gives a like-for-like quality and CPU-time reference for `advshield bench bo`.

Usage: /usr/bin/python3 scripts/skopt_like_reference.py branin|hartmann6 SEEDS [CALLS] [INITIAL] [SEED_BASE]
Prints one line per seed (best value, CPU seconds) and the median and quartiles."""
import sys
import time
import warnings

import numpy as np
from scipy.optimize import fmin_l_bfgs_b
from scipy.stats import norm
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

warnings.filterwarnings("ignore")


def branin(x):
    b, c, t = 5.1 / (4 * np.pi ** 2), 5 / np.pi, 1 / (8 * np.pi)
    return (x[1] - b * x[0] ** 2 + c * x[0] - 6) ** 2 + 10 * (1 - t) * np.cos(x[0]) + 10


A = np.array([[10, 3, 17, 3.5, 1.7, 8], [0.05, 10, 17, 0.1, 8, 14], [3, 3.5, 1.7, 10, 17, 8], [17, 8, 0.05, 10, 0.1, 14]])
P = np.array([[0.1312, 0.1696, 0.5569, 0.0124, 0.8283, 0.5886], [0.2329, 0.4135, 0.8307, 0.3736, 0.1004, 0.9991],
              [0.2348, 0.1451, 0.3522, 0.2883, 0.3047, 0.6650], [0.4047, 0.8828, 0.8732, 0.5743, 0.1091, 0.0381]])


def hartmann6(x):
    return -np.sum(np.array([1.0, 1.2, 3.0, 3.2]) * np.exp(-np.sum(A * (np.asarray(x) - P) ** 2, axis=1)))


FUNCS = {"branin": (branin, [-5.0, 0.0], [10.0, 15.0], 0.39788735772973816),
         "hartmann6": (hartmann6, [0.0] * 6, [1.0] * 6, -3.3223680114155147)}


def posterior(gp, d):
    """Noise-free predictive mean/std and their gradients in original units, as skopt computes them."""
    k1 = gp.kernel_.k1  # ConstantKernel * Matern
    c, ls = k1.k1.constant_value, np.asarray(k1.k2.length_scale, dtype=float)
    X, alpha = gp.X_train_, gp.alpha_
    L = gp.L_
    K_inv = np.linalg.solve(L.T, np.linalg.solve(L, np.eye(len(X))))
    ym, ys = gp._y_train_mean, gp._y_train_std

    def f(U, grad=False):
        D = (U[:, None, :] - X[None, :, :]) / ls  # m x n x d
        r = np.sqrt(np.sum(D ** 2, axis=2))
        e = np.exp(-np.sqrt(5) * r)
        k = c * (1 + np.sqrt(5) * r + 5 / 3 * r ** 2) * e
        mu = ym + ys * k @ alpha
        q = k @ K_inv
        var = np.maximum(c - np.sum(k * q, axis=1), 0)
        sd = ys * np.sqrt(var)
        if not grad:
            return mu, sd
        dk = -c * (5 / 3) * (1 + np.sqrt(5) * r)[:, :, None] * e[:, :, None] * D / ls  # m x n x d
        dmu = ys * np.einsum("mnd,n->md", dk, alpha)
        with np.errstate(divide="ignore", invalid="ignore"):
            dsd = np.where(var[:, None] > 0, -ys * np.einsum("mnd,mn->md", dk, q) / np.sqrt(var)[:, None], 0)
        return mu, sd, dmu, dsd
    return f


def neg_ei(post, U, y_best, xi, grad=False):
    if grad:
        mu, sd, dmu, dsd = post(U, True)
    else:
        mu, sd = post(U)
    out = np.zeros(len(U))
    g = np.zeros_like(U)
    m = sd > 0
    imp = y_best - xi - mu[m]
    z = imp / sd[m]
    cdf, pdf = norm.cdf(z), norm.pdf(z)
    out[m] = imp * cdf + sd[m] * pdf
    if grad:
        if np.all(m):
            g = -cdf[:, None] * dmu + pdf[:, None] * dsd
        return -out, -g
    return -out


def gp_minimize(func, low, high, n_calls, n_initial, seed, xi=0.01):
    low, high = np.asarray(low), np.asarray(high)
    d = len(low)
    rng = np.random.RandomState(seed)
    gp_seed = rng.randint(0, np.iinfo(np.int32).max)
    U, Y = [], []
    for i in range(n_calls):
        if i < n_initial:
            u = rng.uniform(size=d)
        else:
            kernel = ConstantKernel(1.0, (0.01, 1000.0)) * Matern(np.ones(d), [(0.01, 100.0)] * d, nu=2.5) + \
                WhiteKernel(1.0, (1e-5, 1e5))
            gp = GaussianProcessRegressor(kernel, alpha=1e-10, normalize_y=True, n_restarts_optimizer=2,
                                          random_state=gp_seed).fit(np.array(U), np.array(Y))
            post = posterior(gp, d)
            y_best = np.min(Y)
            cand = rng.uniform(size=(10000, d))
            vals = neg_ei(post, cand, y_best, xi)
            best = None
            for x0 in cand[np.argsort(vals)[:5]]:
                x, fx, _ = fmin_l_bfgs_b(lambda v: tuple(a[0] for a in neg_ei(post, v[None, :], y_best, xi, True)),
                                         x0, bounds=[(0, 1)] * d, maxiter=20)
                if best is None or fx < best[1]:
                    best = (x, fx)
            u = np.clip(best[0], 0, 1)
        U.append(u)
        Y.append(float(func(low + u * (high - low))))
    return np.min(Y)


def main():
    name, seeds = sys.argv[1], int(sys.argv[2])
    calls = int(sys.argv[3]) if len(sys.argv) > 3 else 40
    initial = int(sys.argv[4]) if len(sys.argv) > 4 else 10
    base = int(sys.argv[5]) if len(sys.argv) > 5 else 0
    func, low, high, opt = FUNCS[name]
    best, cpu = [], []
    for s in range(base, base + seeds):
        t0 = time.process_time()
        b = gp_minimize(func, low, high, calls, initial, s)
        cpu.append(time.process_time() - t0)
        best.append(b)
        print(f"{s:6d} {b:14.8g} {b - opt:12.4e} {cpu[-1]:10.3f}", flush=True)
    q = lambda v: (np.quantile(v, 0.5), np.quantile(v, 0.25), np.quantile(v, 0.75))
    print("best value : median %.8g  [q25 %.8g, q75 %.8g]" % q(best))
    print("cpu seconds: median %.4f  [q25 %.4f, q75 %.4f]" % q(cpu))
    print("within 1e-2 of f*: %d/%d" % (sum(b - opt < 1e-2 for b in best), seeds))


if __name__ == "__main__":
    main()
