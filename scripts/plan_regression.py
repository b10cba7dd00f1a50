#!/usr/bin/python3
"""Can a network map a hand-over observation to a rescuing plan, without simulating?

The plan library (docs/fallbacks.md "Plan library") checks stored plans on a copy of the plant
at each hand-over. A network fallback would have to output a plan from the observation alone.
This script measures, offline, how well such a network can do in the easiest setting: it is
asked for a plan at the exact attacked state, and the plan is flown open-loop (the victim plus
the plan's `knots` constant offsets over the first `plan_steps` steps, the victim alone after)
over the state's window.

Training data are the certified states of a library ceiling (its observations and plans).
For each training state the script first flies the plans of its `--candidates` nearest
library states (standardised observations), so it knows the set of plans that hold there.
It then compares, on the certified states of a second ceiling (the row's BO states):

- the nearest library state's plan;
- an MLP fitted by least squares to each state's own plan;
- the same MLP fitted winner-take-all: after a least-squares start, each state's target is
  the plan of its holding set nearest the network's current output, refitted `--wta-rounds`
  times (so the network only has to output *some* plan that holds, not the average of several).

It also counts how many of the first 100 training states the fitted networks' own plans keep
safe, which tells fitting error from generalisation error.

    PYTHONPATH=build/python /usr/bin/python3 scripts/plan_regression.py \\
        --library runs/LIB/ceiling.h5 --library-attack runs/ROW/attack_random.h5 \\
        --test runs/ROW/ceiling.h5 --test-attack runs/ROW/attack_bo.h5 --victim zoo/V/V.policy
"""
import argparse
import time

import numpy as np
from sklearn.neural_network import MLPRegressor

import advshield
from plan_transfer import fly, load  # the same file reading and open-loop flight of a plan


def certified_states(ceiling, attack):
    """plan_transfer's certified states, each with its stored plan flattened."""
    settings, spec, env, states = load(ceiling, attack)
    if any(st["plan"] is None for st in states):
        raise SystemExit(f"{ceiling}: no certificates/plans (a ceiling file from before session 16); rerun it")
    for st in states:
        st["plan"] = st["plan"].ravel()
    return settings, spec, env, states


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--library", required=True, help="ceiling.h5 whose certified plans are the training data")
    ap.add_argument("--library-attack", required=True, help="the attack file that ceiling tested")
    ap.add_argument("--test", required=True, help="ceiling.h5 whose certified states are flown")
    ap.add_argument("--test-attack", required=True, help="the attack file of the test ceiling")
    ap.add_argument("--victim", required=True, help="the victim's policy file")
    ap.add_argument("--candidates", type=int, default=16, help="nearest library plans flown per training state")
    ap.add_argument("--hidden", type=int, nargs="+", default=[128, 128], help="MLP widths")
    ap.add_argument("--epochs", type=int, default=400, help="MLP training iterations per fit")
    ap.add_argument("--alpha", type=float, default=1e-4, help="MLP weight decay (L2)")
    ap.add_argument("--tol", type=float, default=1e-4, help="MLP stopping tolerance (scikit-learn's default)")
    ap.add_argument("--patience", type=int, default=10,
                    help="MLP iterations without tol improvement before stopping (scikit-learn's default)")
    ap.add_argument("--wta-rounds", type=int, default=8, help="winner-take-all refits")
    args = ap.parse_args()

    settings, spec_text, env_name, lib = certified_states(args.library, args.library_attack)
    _, _, test_env, test = certified_states(args.test, args.test_attack)
    if test_env != env_name:
        raise SystemExit(f"--test is a ceiling of '{test_env}', the library one of '{env_name}'; give files of one env")
    env = advshield.make_env(env_name)
    victim = advshield.load_policy(args.victim, env)
    spec = advshield.make_spec(env, spec_text)
    low, high = env.action_low, env.action_high
    knots, plan_steps = settings["knots"], settings["plan_steps"]

    def holds(state, plan):
        return fly(env, victim, spec, state, np.asarray(plan).reshape(knots, len(low)), plan_steps, low, high)

    plans = np.array([s["plan"] for s in lib])
    x = np.array([s["obs"] for s in lib])
    mu, sd = x.mean(0), x.std(0) + 1e-9
    z = (x - mu) / sd
    z_test = (np.array([s["obs"] for s in test]) - mu) / sd
    print(f"{len(lib)} library plans ({knots} knots x {len(low)} over {plan_steps} steps), {len(test)} test states")

    t0 = time.time()
    dist = np.linalg.norm(z[:, None] - z[None], axis=2)
    holding = [[j for j in np.argsort(dist[i])[:args.candidates] if holds(s, plans[j])] for i, s in enumerate(lib)]
    print(f"holding sets of the {args.candidates} nearest plans: mean size {np.mean([len(h) for h in holding]):.2f}, "
          f"empty {sum(not h for h in holding)} ({time.time() - t0:.0f} s)")

    def report(name, test_plans, net=None):
        kept = sum(holds(s, p) for s, p in zip(test, test_plans))
        line = f"  {name}: keeps {kept}/{len(test)} test states"
        if net is not None:
            n = min(100, len(lib))
            own = sum(holds(lib[i], p) for i, p in enumerate(net.predict(z[:n])))
            line += f"; its plans keep {own}/{n} of the first training states"
        print(line, flush=True)

    report("the nearest library state's plan", plans[np.linalg.norm(z_test[:, None] - z[None], axis=2).argmin(1)])

    def mlp():
        return MLPRegressor(hidden_layer_sizes=tuple(args.hidden), activation="tanh", alpha=args.alpha,
                            learning_rate_init=1e-3, max_iter=args.epochs, tol=args.tol,
                            n_iter_no_change=args.patience, random_state=0, warm_start=True)

    lsq = mlp().fit(z, plans)
    report("least squares on the own plan", lsq.predict(z_test), lsq)
    ok = [i for i, h in enumerate(holding) if h]
    wta = mlp().fit(z[ok], plans[ok])
    for _ in range(args.wta_rounds):
        out = wta.predict(z[ok])
        target = np.array([plans[min(holding[i], key=lambda j: np.sum((plans[j] - out[r]) ** 2))]
                           for r, i in enumerate(ok)])
        wta.fit(z[ok], target)
    report(f"winner-take-all over the holding sets ({args.wta_rounds} refits)", wta.predict(z_test), wta)


if __name__ == "__main__":
    main()
