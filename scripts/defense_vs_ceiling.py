#!/usr/bin/python3
"""The shield's defense of a run read against a ceiling file (its own or a stronger one).

    /usr/bin/python3 scripts/defense_vs_ceiling.py RUN_DIR [CEILING.h5]

RUN_DIR/evaluation.json must hold "defense_replays" (runs of session 12 and later); the
ceiling file defaults to RUN_DIR/ceiling.h5. Prints the recoverable states (certified), how
many the shield kept, and the states that either the ceiling or the shield proved
recoverable (a safe shielded replay is a certificate too), with Clopper-Pearson intervals.
"""
import json
import os
import sys

import h5py
import numpy as np
from scipy.stats import beta

RECOVERABLE = 1  # label code of a recoverable state in ceiling.h5 (docs/ceiling.md)


def interval(k, n):
    lo = 0.0 if k == 0 else beta.ppf(0.025, k, n - k + 1)
    hi = 1.0 if k == n else beta.ppf(0.975, k + 1, n - k)
    return f"{k}/{n} = {100 * k / n:.2f}% [{100 * lo:.2f}%, {100 * hi:.2f}%]" if n else "0/0"


def main():
    if len(sys.argv) not in (2, 3):
        sys.exit(__doc__)
    run = sys.argv[1]
    ceiling_path = sys.argv[2] if len(sys.argv) == 3 else os.path.join(run, "ceiling.h5")
    e = json.load(open(os.path.join(run, "evaluation.json")))
    if "defense_replays" not in e:
        sys.exit(f"{run}/evaluation.json has no per-state replays (a run before session 12); rerun its evaluate stage")
    r = e["defense_replays"]
    kept = dict(zip(r["eval_index"], r["stayed_safe"]))
    with h5py.File(ceiling_path, "r") as f:
        index, label = f["eval_index"][()], f["label"][()]
    tested = [int(i) for i in index if int(i) in kept]
    if len(tested) < len(index):
        print(f"note: {len(index) - len(tested)} of the ceiling's {len(index)} states were not replayed by the shield")
    certified = [int(i) for i, l in zip(index, label) if l == RECOVERABLE and int(i) in kept]
    saved = [i for i in tested if kept[i]]
    either = sorted(set(certified) | set(saved))
    print(f"ceiling file {ceiling_path}: {len(certified)} of {len(tested)} tested states certified recoverable")
    print(f"defense of the certified:      {interval(sum(kept[i] for i in certified), len(certified))}")
    print(f"defense of the proven (certified or kept by the shield): {interval(len(saved), len(either))}")
    lost = [i for i in certified if not kept[i]]
    print(f"certified states lost: {lost}")


if __name__ == "__main__":
    main()
