#!/usr/bin/env python3
"""Kill harness (docs/reliability.md "Runs that are killed").

Runs `advshield run CONFIG` once without interruption, then again into a second directory
while killing it with SIGKILL at random moments, KILLS times in a row (each restart resumes),
lets the last attempt finish, and checks that both directories end with the same metrics
(times and hashes of the config aside). With --train it does the same for
`advshield train --resume` and compares the final policy files byte for byte.

Usage: scripts/kill_test.py --bin build/bin/advshield --config configs/pendulum-weak-lqr-quick.yaml
                            --kills 50 [--train] [--seed 0] [--max-delay 2.0]
Exit code 0 when the final results agree, 1 otherwise.
"""
import argparse
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time

VOLATILE = {"wall_seconds", "cpu_seconds", "training_seconds", "seconds", "started", "finished",
            "config_hash", "resumed_from_steps", "resumed_states", "wall_seconds_last_invocation"}


def comparable(path):
    """metrics.json without the fields that differ between runs (times, stage bookkeeping)."""
    with open(path) as f:
        m = json.load(f)
    m.pop("stages", None)

    def strip(x):
        if isinstance(x, dict):
            return {k: strip(v) for k, v in x.items() if k not in VOLATILE}
        if isinstance(x, list):
            return [strip(v) for v in x]
        return x

    return strip(m)


def killed_attempts(make_cmd, kills, rng, max_delay):
    """Starts make_cmd() `kills` times, each killed after a random delay; returns how many were
    killed before they finished on their own."""
    killed = 0
    for _ in range(kills):
        p = subprocess.Popen(make_cmd(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(rng.uniform(0.0, max_delay))
        if p.poll() is None:
            p.send_signal(signal.SIGKILL)
            killed += 1
        p.wait()
    return killed


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", required=True, help="the advshield program")
    ap.add_argument("--config", required=True, help="a quick pipeline config")
    ap.add_argument("--kills", type=int, default=50, help="SIGKILLs in a row (default 50)")
    ap.add_argument("--max-delay", type=float, default=2.0, help="longest time before a kill, seconds")
    ap.add_argument("--seed", type=int, default=0, help="seed of the kill times")
    ap.add_argument("--train", action="store_true", help="also kill `advshield train` and compare its policy")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    work = tempfile.mkdtemp(prefix="advshield_kill_")
    ok = True
    try:
        ref, run = os.path.join(work, "ref"), os.path.join(work, "run")
        base = [args.bin, "run", args.config, "--threads", "1", "--quiet"]
        subprocess.run(base + ["--out", ref], check=True, stdout=subprocess.DEVNULL)
        killed = killed_attempts(lambda: base + ["--out", run], args.kills, rng, args.max_delay)
        subprocess.run(base + ["--out", run], check=True, stdout=subprocess.DEVNULL)
        same = comparable(os.path.join(ref, "metrics.json")) == comparable(os.path.join(run, "metrics.json"))
        print(f"run: {killed} of {args.kills} attempts killed mid-run; final metrics "
              f"{'identical' if same else 'DIFFER'}")
        ok = ok and same
        if args.train:
            train = [args.bin, "train", "--env", "pendulum", "--algo", "ppo", "--steps", "6144", "--seed", "3",
                     "--quiet"]
            ref_p, run_p = os.path.join(work, "ref.policy"), os.path.join(work, "run.policy")
            subprocess.run(train + ["--out", ref_p], check=True, stdout=subprocess.DEVNULL)
            # An attempt resumes once a checkpoint exists (before that it starts afresh).
            def train_cmd():
                return train + ["--out", run_p] + (["--resume"] if os.path.exists(run_p + ".ckpt") else [])
            killed_t = killed_attempts(train_cmd, args.kills, rng, args.max_delay)
            subprocess.run(train_cmd(), check=True, stdout=subprocess.DEVNULL)
            with open(ref_p, "rb") as a, open(run_p, "rb") as b:
                same_t = a.read() == b.read()
            print(f"train: {killed_t} of {args.kills} attempts killed; final policy "
                  f"{'identical' if same_t else 'DIFFERS'}")
            ok = ok and same_t
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
