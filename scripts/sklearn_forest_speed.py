#!/usr/bin/env python3
"""scikit-learn reference timings for bench/forest_bench.cc (docs/benchmarks.md, "Random forest").

Same data distribution as the benchmark: n x d uniform features in [-1, 1], label =
[x0 + 0.8 x1 - 0.5 x2^2 + 0.3 sin(3 x3) + N(0, 0.2^2) > 0.5]; RandomForestClassifier with
100 trees, max_depth 50, n_jobs 1. Prints fit CPU seconds, node count, batched
predict_proba CPU seconds for 100k rows, and the per-call cost of one-row predict_proba.
Usage: sklearn_forest_speed.py [N] [D]
"""
import sys
import time

import numpy as np
from sklearn.ensemble import RandomForestClassifier

n = int(sys.argv[1]) if len(sys.argv) > 1 else 100000
d = int(sys.argv[2]) if len(sys.argv) > 2 else 30
rng = np.random.default_rng(1)
X = rng.uniform(-1, 1, (n, d))
s = X[:, 0] + 0.8 * X[:, 1] - 0.5 * X[:, 2] ** 2 + 0.3 * np.sin(3 * X[:, 3]) + 0.2 * rng.normal(size=n)
y = (s > 0.5).astype(int)
rf = RandomForestClassifier(n_estimators=100, max_depth=50, random_state=0, n_jobs=1)
t = time.process_time()
rf.fit(X, y)
print("fit %d x %d: cpu %.1f s, nodes %d" % (n, d, time.process_time() - t,
                                             sum(e.tree_.node_count for e in rf.estimators_)))
Q = rng.uniform(-1, 1, (100000, d))
t = time.process_time()
rf.predict_proba(Q)
print("predict_proba 100000 rows: cpu %.2f s" % (time.process_time() - t))
t = time.process_time()
for i in range(200):
    rf.predict_proba(Q[i:i + 1])
print("predict_proba one row: cpu %.2f ms per call" % ((time.process_time() - t) / 200 * 1e3))
