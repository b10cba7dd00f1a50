"""Independent recoverability check for car-platoon-4 attack sets (used by ceiling_test.cc).

Re-decides every state of a ceiling file with scipy's HiGHS LP over the full window: the
platoon model is transcribed here from docs/envs.md (not read from the library), the states
are eliminated (x_t = A^t x0 + sum_k A^(t-1-k) B u_k), and the smallest slack s of
|x_i| < hi_i over steps 1..W is maximised. Prints "tested N recoverable R mismatches M".
usage: independent_lp.py attack.h5 ceiling.h5 [STRIDE]   (every STRIDE-th tested state; default 1)
"""
import sys

import h5py
import numpy as np
from scipy.optimize import linprog

A = np.eye(7)
A[1, 2] = A[3, 4] = A[5, 6] = 0.1
B = np.zeros((7, 4))
B[0, 0] = 0.1
B[2, 0], B[2, 1] = 0.1, -0.1
B[4, 1], B[4, 2] = 0.1, -0.1
B[6, 2], B[6, 3] = 0.1, -0.1
HI = np.array([2.0, 0.5, 0.35, 0.5, 1.0, 0.5, 1.0])
U = 10.0


def best_slack(x0, window):
    n, m = B.shape
    start = np.min(HI - np.abs(x0))
    if start <= 1e-9:
        return start
    nu = window * m
    rows, rhs = [], []
    free = x0.copy()          # A^t x0
    gain = np.zeros((n, nu))  # d x_t / d u
    for t in range(window):
        free = A @ free
        gain = A @ gain
        gain[:, t * m:(t + 1) * m] += B
        for sign in (1.0, -1.0):  # sign * x_t + s <= HI
            rows.append(np.hstack([sign * gain, np.ones((n, 1))]))
            rhs.append(HI - sign * free)
    c = np.zeros(nu + 1)
    c[-1] = -1.0
    bounds = [(-U, U)] * nu + [(None, min(start, 1e3))]
    res = linprog(c, A_ub=np.vstack(rows), b_ub=np.concatenate(rhs), bounds=bounds, method="highs")
    assert res.status == 0, res.message
    return -res.fun


def main():
    attack = h5py.File(sys.argv[1], "r")
    ceiling = h5py.File(sys.argv[2], "r")
    states = attack["evals/perturbed_state"][:]
    stride = int(sys.argv[3]) if len(sys.argv) > 3 else 1
    idx = ceiling["eval_index"][::stride]
    window = ceiling["window"][::stride]
    label = ceiling["label"][::stride]
    mismatches = 0
    for i, w, lab in zip(idx, window, label):
        s = best_slack(states[i], int(w))
        if abs(s) < 1e-7:  # too close to zero for a floating-point solver to call
            continue
        mismatches += int((s > 1e-9) != (lab == 1))
    print(f"tested {len(idx)} recoverable {int((label == 1).sum())} mismatches {mismatches}")


main()
