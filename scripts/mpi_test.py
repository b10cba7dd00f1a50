#!/usr/bin/env python3
"""MPI harness (docs/cluster.md "Checking a cluster build").

Runs a quick pipeline and the attack, ceiling and evaluate commands once as a single process
and again under `mpirun -n 2` and `mpirun -n 3 --oversubscribe` (3 ranks on this machine's 2
cores), and checks that the ranks wrote the same files: every HDF5 dataset byte for byte,
every HDF5 attribute and JSON field equal, the recorded times and thread counts aside. With
--kill it also kills one rank of an MPI pipeline run with SIGKILL, checks that the job fails,
reruns it and checks that the final files are the single process's.

Usage: scripts/mpi_test.py --bin build/bin/advshield --config configs/pendulum-weak-lqr-quick.yaml
                           [--mpirun mpirun] [--kill]
Exit code 0 when every comparison agrees, 1 otherwise.
"""
import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import h5py
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from kill_test import VOLATILE  # noqa: E402  (the fields that differ between identical runs)

VOLATILE_ATTRS = VOLATILE | {"threads"}
SKIPPED_FILES = {"manifest.json"}  # times and hashes of the run's own bookkeeping


def strip(x):
    if isinstance(x, dict):
        return {k: strip(v) for k, v in x.items() if k not in VOLATILE_ATTRS and k != "stages"}
    if isinstance(x, list):
        return [strip(v) for v in x]
    return x


def h5_differences(a, b):
    """Differences between two HDF5 files: datasets byte for byte, attributes by value."""
    out = []
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        def attrs(obj):
            return {k: (v.tobytes() if isinstance(v, np.ndarray) else v) for k, v in obj.attrs.items()
                    if k not in VOLATILE_ATTRS}

        def walk(ga, gb, path):
            if attrs(ga) != attrs(gb):
                out.append(f"{path}: attributes differ")
            if set(ga.keys()) != set(gb.keys()):
                out.append(f"{path}: members differ: {sorted(ga.keys())} vs {sorted(gb.keys())}")
                return
            for k in ga.keys():
                oa, ob = ga[k], gb[k]
                if isinstance(oa, h5py.Group):
                    walk(oa, ob, f"{path}/{k}")
                elif oa.dtype != ob.dtype or oa.shape != ob.shape or oa[()].tobytes() != ob[()].tobytes():
                    out.append(f"{path}/{k}: dataset differs")
                elif attrs(oa) != attrs(ob):
                    out.append(f"{path}/{k}: attributes differ")

        walk(fa, fb, "")
    return out


def dir_differences(ref, other):
    """Differences between the .h5 and .json files of two output directories."""
    out = []
    names = sorted(f for f in os.listdir(ref) if f.endswith((".h5", ".json")) and f not in SKIPPED_FILES)
    if not names:
        return [f"{ref} holds no output to compare"]
    for name in names:
        a, b = os.path.join(ref, name), os.path.join(other, name)
        if not os.path.exists(b):
            out.append(f"{name}: missing in {other}")
        elif name.endswith(".h5"):
            out += [f"{name}{d}" for d in h5_differences(a, b)]
        else:
            with open(a) as fa, open(b) as fb:
                if strip(json.load(fa)) != strip(json.load(fb)):
                    out.append(f"{name}: JSON differs")
    leftovers = [f for f in os.listdir(other) if ".tmp" in f or f.endswith(".journal")]
    if leftovers:
        out.append(f"{other} holds temporaries: {leftovers}")
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", required=True, help="the advshield program (built with MPI)")
    ap.add_argument("--config", required=True, help="a quick pipeline config")
    ap.add_argument("--mpirun", default="mpirun", help="the MPI launcher")
    ap.add_argument("--kill", action="store_true", help="also kill one rank of a pipeline run, then resume it")
    args = ap.parse_args()
    env = dict(os.environ)
    if os.geteuid() == 0:  # containers and CI machines often run as root, which Open MPI refuses by default
        env.update(OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    # Open MPI's shared-memory transport without ptrace-based single copy (refused in containers).
    env.setdefault("OMPI_MCA_btl_vader_single_copy_mechanism", "none")
    work = tempfile.mkdtemp(prefix="advshield_mpi_")
    failures = []

    def run(cmd, ranks):
        full = ([args.mpirun, "-n", str(ranks), "--oversubscribe"] if ranks > 0 else []) + [args.bin] + cmd
        t = time.time()
        r = subprocess.run(full, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        if r.returncode != 0:
            raise SystemExit(f"failed ({r.returncode}): {' '.join(full)}\n{r.stderr}")
        return time.time() - t

    def check(label, ref, other):
        d = dir_differences(ref, other)
        print(f"{label}: {'identical' if not d else 'DIFFERENT: ' + '; '.join(d[:5])}")
        if d:
            failures.append(label)

    try:
        ref = os.path.join(work, "ref")
        t = run(["run", args.config, "--threads", "1", "--quiet", "--out", ref], 0)
        print(f"run, one process: {t:.1f} s")
        # Thread counts per rank vary too: 2 ranks x 1 thread, 3 ranks x 2 threads.
        for ranks, threads in ((2, 1), (3, 2)):
            out = os.path.join(work, f"run-n{ranks}")
            t = run(["run", args.config, "--threads", str(threads), "--quiet", "--out", out], ranks)
            check(f"run, {ranks} ranks x {threads} threads ({t:.1f} s)", ref, out)
        attack = os.path.join(ref, "attack_bo.h5")
        commands = {
            "attack random": ["attack", "--env", "pendulum", "--policy", "0.35*lqr", "--method", "random", "--eps",
                              "0.08", "--samples", "3000", "--seed", "5"],
            "attack bo": ["attack", "--env", "pendulum", "--policy", "0.35*lqr", "--method", "bo", "--eps", "0.08",
                          "--stride", "25", "--calls", "12", "--initial", "6", "--seed", "5"],
            "ceiling": ["ceiling", "--env", "pendulum", "--policy", "0.35*lqr", "--attack", attack],
            "evaluate": ["evaluate", "--env", "pendulum", "--policy", "0.35*lqr", "--aux",
                         os.path.join(ref, "aux.policy"), "--detector", os.path.join(ref, "detector.det"),
                         "--attack", attack, "--episodes", "300", "--c-sweep", "3", "--c-sweep-episodes", "100"],
        }
        for name, cmd in commands.items():
            base = os.path.join(work, name.replace(" ", "-"))
            run(cmd + ["--threads", "2", "--out", base + "-1"], 0)
            for ranks in (2, 3):
                run(cmd + ["--threads", "1", "--out", f"{base}-n{ranks}"], ranks)
                check(f"{name}, {ranks} ranks", base + "-1", f"{base}-n{ranks}")
        if args.kill:
            killed_dir = os.path.join(work, "killed")
            cmd = [args.mpirun, "-n", "2", "--oversubscribe", args.bin, "run", args.config, "--threads", "1",
                   "--quiet", "--out", killed_dir]
            p = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            # Kill rank 1 once the run is past its first stages (the random attack is written).
            victim = None
            deadline = time.time() + 120
            while time.time() < deadline and p.poll() is None:
                if os.path.exists(os.path.join(killed_dir, "attack_random.h5")):
                    victim = rank_pid(p.pid, 1)
                    if victim:
                        os.kill(victim, signal.SIGKILL)
                        break
                time.sleep(0.05)
            code = p.wait()
            print(f"kill: rank 1 (pid {victim}) killed mid-run; the job exited with {code}")
            if victim is None or code == 0:
                failures.append("kill: no rank was killed mid-run or the job did not fail")
            subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL)
            check("kill: the rerun after the killed rank", ref, killed_dir)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    if failures:
        print(f"{len(failures)} comparison(s) failed: {failures}")
    return 1 if failures else 0


def rank_pid(launcher_pid, rank):
    """The pid of MPI rank `rank` among the processes started by the launcher (Open MPI)."""
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            with open(f"/proc/{pid}/environ", "rb") as f:
                environ = f.read().split(b"\0")
            with open(f"/proc/{pid}/stat") as f:
                parent = int(f.read().rsplit(")", 1)[1].split()[1])
        except OSError:
            continue
        if parent == launcher_pid and f"OMPI_COMM_WORLD_RANK={rank}".encode() in environ:
            return int(pid)
    return None


if __name__ == "__main__":
    sys.exit(main())
