#!/usr/bin/env python3
"""Reference run of scikit-learn's RandomForestClassifier for tests/forest/forest_test.cc.

Reads a training CSV (and optionally a test CSV): one row per sample, the feature columns
followed by the integer class label in the last column, no header. Fits
RandomForestClassifier with the given options and prints one JSON object on stdout:
  {"importances": [...], "test_accuracy": a or null, "n_nodes": total nodes of all trees,
   "train_seconds": s, "sklearn": "x.y.z"}
Exit code 3 if scikit-learn is not installed (the C++ test then skips).

Usage: sklearn_importances.py TRAIN.csv [--test TEST.csv] [--trees 100] [--max-depth 50]
       [--max-features sqrt|all|K] [--min-samples-leaf 1] [--seed 0] [--jobs 1]
       [--no-bootstrap]
"""
import argparse
import json
import sys
import time


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("train")
    ap.add_argument("--test")
    ap.add_argument("--trees", type=int, default=100)
    ap.add_argument("--max-depth", type=int, default=50, help="0 = unlimited")
    ap.add_argument("--max-features", default="sqrt", help="sqrt, all or an integer")
    ap.add_argument("--min-samples-leaf", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--no-bootstrap", action="store_true", help="every tree sees every sample once")
    args = ap.parse_args()
    try:
        import numpy as np
        import sklearn
        from sklearn.ensemble import RandomForestClassifier
    except ImportError as e:
        print(f"scikit-learn is not available: {e}", file=sys.stderr)
        return 3

    def load(path):
        data = np.loadtxt(path, delimiter=",", ndmin=2)
        return data[:, :-1], data[:, -1].astype(int)

    X, y = load(args.train)
    if args.max_features == "sqrt":
        max_features = "sqrt"
    elif args.max_features == "all":
        max_features = None
    else:
        max_features = int(args.max_features)
    rf = RandomForestClassifier(
        n_estimators=args.trees,
        max_depth=None if args.max_depth == 0 else args.max_depth,
        max_features=max_features,
        min_samples_leaf=args.min_samples_leaf,
        bootstrap=not args.no_bootstrap,
        random_state=args.seed,
        n_jobs=args.jobs,
    )
    t0 = time.perf_counter()
    rf.fit(X, y)
    seconds = time.perf_counter() - t0
    accuracy = None
    if args.test:
        Xt, yt = load(args.test)
        accuracy = float(rf.score(Xt, yt))
    print(json.dumps({
        "importances": [float(v) for v in rf.feature_importances_],
        "test_accuracy": accuracy,
        "n_nodes": int(sum(t.tree_.node_count for t in rf.estimators_)),
        "train_seconds": seconds,
        "sklearn": sklearn.__version__,
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
