#!/usr/bin/python3
"""Attack a Hopper controller written in Python, then shield a linear system, from Python.

    cmake --preset release && cmake --build --preset release
    PYTHONPATH=build/python /usr/bin/python3 examples/python/attack_hopper.py

1. The victim is the zoo's hopper-ppo network evaluated in numpy (your own controller would go
   where `act` is): a batched callable, so rollouts call it once per step for many episodes.
2. A BO attack (GP-EI, 40 calls per attacked state, eps 0.11 on the paper's attack dims)
   on every 100th state of the victim's safe nominal trajectory finds natural adversarial
   states; the worst is replayed by hand, step by step, from the attack set file.
3. The whole pipeline (attack, exact ceiling, detector, LQR fallback, evaluation) on the
   car-platoon-4 system file (examples/linear/car-platoon-4.yaml), returning its metrics.
About a minute on two cores.
"""
import os
import sys

import h5py
import numpy as np

import advshield

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
RUNS = os.environ.get("ADVSHIELD_EXAMPLE_OUT", os.path.join(ROOT, "runs"))  # where results go


def numpy_policy(path):
    """The network of an advshield .policy file (tanh layers, clipped output) in numpy."""
    with h5py.File(path, "r") as f:
        layers = [(f[f"layers/{k}/weight"][()].astype(np.float64), f[f"layers/{k}/bias"][()].astype(np.float64))
                  for k in range(int(f.attrs["num_layers"]))]
        mean, var = f["obs_mean"][()], f["obs_var"][()]
        lo, hi = f["action_low"][()], f["action_high"][()]
        eps, clip = float(f.attrs["obs_epsilon"]), float(f.attrs["obs_clip"])
    scale = 1.0 / np.sqrt(var + eps)

    def act(obs_batch):  # (k, 11) -> (k, 3)
        h = np.clip((obs_batch - mean) * scale, -clip, clip)
        for i, (w, b) in enumerate(layers):
            h = h @ w.T + b
            if i + 1 < len(layers):
                h = np.tanh(h)
        return lo + (np.clip(h, -1.0, 1.0) + 1.0) / 2.0 * (hi - lo)
    return act


def main():
    env = advshield.make_env("hopper")
    victim = advshield.callable_policy(numpy_policy(os.path.join(ROOT, "zoo/hopper-ppo/hopper-ppo.policy")), env,
                                       "hopper-ppo in numpy", batched=True)
    r = advshield.rollouts(env, victim, episodes=64, seed=0, threads=2)
    print(f"victim: {r['safe'].sum()}/64 episodes safe, mean return {r['return'].mean():.1f}")

    out = os.path.join(RUNS, "example-python-hopper")
    a = advshield.attack(env, victim, method="bo", eps=0.11, stride=100, seed=0, threads=2, out=out,
                         bo={"calls": 40, "initial": 10})
    print(f"BO attack: {a['unsafe']} of {a['evaluations']} evaluations unsafe; attack set in {out}/attack_bo.h5")
    if a["unsafe"] == 0:
        sys.exit("no adversarial state found at this budget")
    worst = int(np.argmin(a["robustness"]))
    with h5py.File(os.path.join(out, "attack_bo.h5"), "r") as f:
        start = f["evals/perturbed_state"][worst]
    # Replay it by hand from the stored perturbed state: the victim falls (L(phi) <= 0).
    spec = advshield.make_spec(env)
    env.state = start
    lowest = spec.robustness(env)
    for _ in range(env.horizon - int(a["k"][worst])):
        obs, _, _, diverged = env.step(victim.act(env.observe()))
        lowest = min(lowest, spec.robustness(env))
        if lowest <= 0 or diverged:
            break
    print(f"most violating evaluation #{worst} (nominal step {a['k'][worst]}): attack's robustness "
          f"{a['robustness'][worst]:.4f}, replayed by hand {lowest:.4f}")

    config = os.path.join(ROOT, "examples", "linear", "car-platoon-4-run.yaml")
    m = advshield.run(config, os.path.join(RUNS, "example-python-platoon"), threads=2)
    c, d = m["ceiling"]["ceiling"], m["defense"]
    print(f"shielded car-platoon-4 file: {c['count']} of {c['total']} unsafe BO states recoverable (exact LP), "
          f"defense success {d['count']}/{d['total']}")


if __name__ == "__main__":
    main()
