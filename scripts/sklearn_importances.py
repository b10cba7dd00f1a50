#!/usr/bin/env python3
"""Reference runs of scikit-learn's RandomForestClassifier for tests/forest/sklearn_test.cc.

Reads a training CSV (and optionally a test CSV): one row per sample, the feature columns
followed by the integer class label in the last column, no header. Fits
RandomForestClassifier with the given options and prints one JSON object per fit on its own
line of stdout:
  {"importances": [...], "test_accuracy": a or null, "n_nodes": total nodes of all trees,
   "train_seconds": s, "sklearn": "x.y.z"}
Each --config KEY=VALUE[,KEY=VALUE...] adds one fit with those options overriding the
command-line ones (keys: max_depth, min_samples_leaf, class_weight); without --config there
is one fit. Exit code 3 if scikit-learn is not installed (the C++ test then skips).

Usage: sklearn_importances.py TRAIN.csv [--test TEST.csv] [--trees 100] [--max-depth 50]
       [--max-features sqrt|all|K] [--min-samples-leaf 1] [--seed 0] [--jobs 1]
       [--no-bootstrap] [--class-weight none|balanced] [--config K=V,... ...]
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
    ap.add_argument("--class-weight", default="none", choices=["none", "balanced"])
    ap.add_argument("--config", action="append", default=[], help="KEY=VALUE,... overrides for one more fit")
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
    test = load(args.test) if args.test else None
    if args.max_features == "sqrt":
        max_features = "sqrt"
    elif args.max_features == "all":
        max_features = None
    else:
        max_features = int(args.max_features)

    base = {"max_depth": args.max_depth, "min_samples_leaf": args.min_samples_leaf,
            "class_weight": args.class_weight}
    configs = []
    for text in args.config or [""]:
        cfg = dict(base)
        for item in filter(None, text.split(",")):
            key, _, value = item.partition("=")
            if key not in cfg:
                print(f"unknown --config key '{key}'; use one of {sorted(cfg)}", file=sys.stderr)
                return 2
            cfg[key] = value if key == "class_weight" else int(value)
        configs.append(cfg)

    for cfg in configs:
        rf = RandomForestClassifier(
            n_estimators=args.trees,
            max_depth=None if cfg["max_depth"] == 0 else cfg["max_depth"],
            max_features=max_features,
            min_samples_leaf=cfg["min_samples_leaf"],
            bootstrap=not args.no_bootstrap,
            class_weight=None if cfg["class_weight"] == "none" else cfg["class_weight"],
            random_state=args.seed,
            n_jobs=args.jobs,
        )
        t0 = time.perf_counter()
        rf.fit(X, y)
        seconds = time.perf_counter() - t0
        accuracy = float(rf.score(*test)) if test else None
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
