#!/usr/bin/python3
"""The cost of a Python victim: the same controller as a native policy, as a Python callable
called once per observation, and as a batched callable called once per step for a block of
64 episodes (docs/python.md). Prints env steps per second for each and the ratios, then the
wall time of a BO attack with each (the batched callable's searches run together), of the
sampling ceiling of hopper-ppo's attack (the candidates of each iteration run together), and
of a shield's evaluation around each (the replays and episodes run in lockstep blocks).

    PYTHONPATH=build/python /usr/bin/python3 bench/python_callable.py [--threads 2]
"""
import argparse
import os
import sys
import tempfile
import time

import numpy as np

import advshield

# The zoo network in numpy: the example's reader (examples/python/attack_hopper.py).
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "examples", "python"))
from attack_hopper import numpy_policy  # noqa: E402


def rate(env, policy, episodes, threads):
    t0 = time.perf_counter()
    r = advshield.rollouts(env, policy, episodes=episodes, seed=1, threads=threads)
    dt = time.perf_counter() - t0
    return r["steps"].sum() / dt, r


def lqr_gain(env):
    from scipy.linalg import solve_discrete_are
    m = env.linear_model()
    A, B, Q, R = m["A"], m["B"], np.diag(m["q_diag"]), np.diag(m["r_diag"])
    P = solve_discrete_are(A, B, Q, R)
    return np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--episodes", type=int, default=256)
    args = ap.parse_args()
    print(f"threads {args.threads}, {args.episodes} episodes per case")
    print(f"{'case':44s} {'steps/s':>12s} {'vs native':>10s}")

    # A linear env: the controller is one small matrix-vector product, so the Python call is
    # nearly all of the cost.
    env = advshield.make_env("car-platoon-4")
    K = lqr_gain(env)
    lo, hi = env.action_low, env.action_high
    native, _ = rate(env, advshield.load_policy("lqr", env), args.episodes, args.threads)
    one = advshield.callable_policy(lambda x: np.clip(-K @ x, lo, hi), env, "lqr per observation")
    many = advshield.callable_policy(lambda X: np.clip(-X @ K.T, lo, hi), env, "lqr batched", batched=True)
    per_obs, _ = rate(env, one, args.episodes, args.threads)
    batched, _ = rate(env, many, args.episodes, args.threads)
    print(f"{'car-platoon-4, native lqr':44s} {native:12.0f} {1.0:10.2f}")
    print(f"{'car-platoon-4, Python lqr, per observation':44s} {per_obs:12.0f} {per_obs / native:10.3f}")
    print(f"{'car-platoon-4, Python lqr, batched':44s} {batched:12.0f} {batched / native:10.3f}")

    # A MuJoCo robot with the zoo's hopper-ppo (11-64-64-3 tanh): native (float32 Eigen) and
    # the same network in numpy (float64, docs/policy-format.md), so both walk alike.
    env = advshield.make_env("hopper")
    path = "zoo/hopper-ppo/hopper-ppo.policy"
    native, _ = rate(env, advshield.load_policy(path, env), args.episodes // 4, args.threads)
    net = numpy_policy(path)
    one = advshield.callable_policy(lambda x: net(x[None, :])[0], env, "mlp per observation")
    many = advshield.callable_policy(net, env, "mlp batched", batched=True)
    per_obs, _ = rate(env, one, args.episodes // 4, args.threads)
    batched, _ = rate(env, many, args.episodes // 4, args.threads)
    print(f"{'hopper-ppo, native':44s} {native:12.0f} {1.0:10.2f}")
    print(f"{'hopper-ppo in numpy, per observation':44s} {per_obs:12.0f} {per_obs / native:10.3f}")
    print(f"{'hopper-ppo in numpy, batched':44s} {batched:12.0f} {batched / native:10.3f}")

    # A BO attack (GP-EI, 20 calls on every 50th nominal state): the rollouts are a part of
    # the cost only, the GP fits the rest.
    print(f"{'BO attack':44s} {'seconds':>12s} {'vs native':>10s}")
    for name, env, native_policy, one, many in [
            ("car-platoon-4", advshield.make_env("car-platoon-4"), "lqr",
             advshield.callable_policy(lambda x: np.clip(-K @ x, lo, hi),
                                       advshield.make_env("car-platoon-4"), "lqr per observation"),
             advshield.callable_policy(lambda X: np.clip(-X @ K.T, lo, hi),
                                       advshield.make_env("car-platoon-4"), "lqr batched", batched=True)),
            ("hopper-ppo", env, path,
             advshield.callable_policy(lambda x: net(x[None, :])[0], env, "mlp per observation"),
             advshield.callable_policy(net, env, "mlp batched", batched=True))]:
        kw = dict(method="bo", eps=0.11 if name == "hopper-ppo" else 0.5, stride=50, seed=3, threads=args.threads,
                  bo={"calls": 20, "initial": 8})
        times = []
        for policy in (advshield.load_policy(native_policy, env), one, many):
            t0 = time.perf_counter()
            advshield.attack(env, policy, **kw)
            times.append(time.perf_counter() - t0)
        for label, t in zip(("native", "Python, per observation", "Python, batched"), times):
            print(f"{name + ', ' + label:44s} {t:12.2f} {times[0] / t:10.3f}")

    # The sampling ceiling (32 x 5 candidates per state, at most) of 20 unsafe states of a
    # hopper-ppo BO attack. The numpy network (float64) flies another nominal trajectory than
    # the native one (float32), so each has its own attack set: the native ceiling is a
    # reference, the two Python rows share a set.
    print(f"{'ceiling, 20 states':44s} {'seconds':>12s} {'vs native':>10s}")
    one = advshield.callable_policy(lambda x: net(x[None, :])[0], env, "mlp per observation")
    many = advshield.callable_policy(net, env, "mlp batched", batched=True)
    times = []
    for policy, maker in ((advshield.load_policy(path, env), None), (one, one), (many, one)):
        with tempfile.TemporaryDirectory() as tmp:
            advshield.attack(env, maker or policy, method="bo", eps=0.11, stride=50, seed=3, threads=args.threads,
                             bo={"calls": 20, "initial": 8}, out=tmp)
            t0 = time.perf_counter()
            c = advshield.ceiling(env, policy, os.path.join(tmp, "attack_bo.h5"), method="sampling",
                                  max_states=20, seed=1, threads=args.threads)
            times.append(time.perf_counter() - t0)
            print(f"{'  ' + policy.describe():44s} recoverable {c['recoverable']}/{c['tested']}")
    for label, t in zip(("native (its own attack set)", "Python, per observation", "Python, batched"), times):
        print(f"{'hopper-ppo, ' + label:44s} {t:12.2f} {times[0] / t:10.3f}")

    # A shield's evaluation (replays of the unsafe BO states and 50 paired episodes): a forest
    # detector from a short pipeline on the native victim, the zoo's SAC victim as the fallback.
    print(f"{'shield evaluation':44s} {'seconds':>12s} {'vs native':>10s}")
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    sac = advshield.load_policy(os.path.join(root, "zoo", "hopper-sac", "hopper-sac.policy"), env)
    with tempfile.TemporaryDirectory() as tmp:
        config = os.path.join(tmp, "detector.yaml")
        with open(config, "w") as f:
            f.write(f"""name: bench-python-shield
env: hopper
victim: {os.path.join(root, path)}
attack: {{eps: 0.11}}
random: {{enabled: false}}
bo: {{stride: 50, calls: 20, initial: 8}}
ceiling: {{enabled: false}}
features: {{enabled: false}}
detector: {{kind: forest, data: [bo]}}
""")
        advshield.run(config, os.path.join(tmp, "run"), threads=args.threads, stop_after="detector")
        detector = advshield.load_detector(os.path.join(tmp, "run", "detector.det"), env)
        advshield.attack(env, one, method="bo", eps=0.11, stride=50, seed=3, threads=args.threads,
                         bo={"calls": 20, "initial": 8}, out=os.path.join(tmp, "numpy"))
        times = []
        for victim, attack in ((advshield.load_policy(path, env), os.path.join(tmp, "run", "attack_bo.h5")),
                               (one, os.path.join(tmp, "numpy", "attack_bo.h5")),
                               (many, os.path.join(tmp, "numpy", "attack_bo.h5"))):
            shield = advshield.make_shield(victim, sac, detector)
            t0 = time.perf_counter()
            e = advshield.evaluate(env, shield, attack, episodes=50, c_sweep=0, threads=args.threads)
            times.append(time.perf_counter() - t0)
            print(f"{'  ' + victim.describe():44s} defense {e['defense']['count']}/{e['defense']['total']}")
    for label, t in zip(("native (its own attack set)", "Python, per observation", "Python, batched"), times):
        print(f"{'hopper-ppo shield, ' + label:44s} {t:12.2f} {times[0] / t:10.3f}")

if __name__ == "__main__":
    main()
