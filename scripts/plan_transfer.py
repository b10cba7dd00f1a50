#!/usr/bin/python3
"""Do rescuing corrections carry over between nearby adversarial states?

A fallback network that outputs a whole correction plan at the hand-over (the offsets of the
ceiling's certificates: `knots` constant offsets over the first `plan_steps` steps, added to
the victim's action, the victim flying the rest) can only work if the plan that rescues one
state also rescues states near it. This script measures that on a run's certified states,
leave-one-out: it recovers each certificate's offsets (the certificate stores the executed
actions; where an action is not clipped, action - victim's action is the offset), then flies
each certified state with the offsets of its nearest certified neighbours and counts how many
stay safe over their window (docs/fallbacks.md "Do corrections carry over").

    PYTHONPATH=build/python /usr/bin/python3 scripts/plan_transfer.py runs/NAME [--neighbours 1 5]
"""
import argparse
import json
import os
import sys

import h5py
import numpy as np

import advshield


def load(ceiling, attack):
    """The certified states of a sampling ceiling file, with their starts from its attack file."""
    with h5py.File(ceiling, "r") as f:
        settings = json.loads(f.attrs["settings"])
        label = f["label"][:]
        index = f["eval_index"][:]
        window = f["window"][:]
        rows = f["certificates/offsets"][:].astype(np.int64)
        actions = f["certificates/actions"][:]
        # Files since session 16 store each certificate's plan; older ones have it recovered.
        plans = f["certificates/plans"][:] if "plans" in f["certificates"] else None
        spec = f.attrs["spec"]
        spec = spec.decode() if isinstance(spec, bytes) else spec
        env_name = f.attrs["env"]
        env_name = env_name.decode() if isinstance(env_name, bytes) else env_name
    with h5py.File(attack, "r") as f:
        starts = f["evals/perturbed_state"][:]
        obs = f["evals/perturbed_obs"][:]
    certified = [i for i in range(len(label)) if rows[i + 1] > rows[i]]
    return settings, spec, env_name, [
        dict(eval_index=int(index[i]), window=int(window[i]), start=starts[index[i]], obs=obs[index[i]],
             actions=actions[rows[i]:rows[i + 1]], plan=None if plans is None else plans[i]) for i in certified]


def offsets_of(env, victim, state, knots, plan, low, high):
    """The certificate's offsets (knots x action_dim): the median over each segment of the
    unclipped action - victim action."""
    env.state = state["start"]
    diffs = [[] for _ in range(knots)]
    for t in range(min(plan, len(state["actions"]))):
        a = state["actions"][t]
        v = victim.act(env.observe())
        inside = (a > low) & (a < high)
        seg = t * knots // plan
        diffs[seg].append(np.where(inside, a - v, np.nan))
        env.step(a)
    theta = np.zeros((knots, len(low)))
    for s in range(knots):
        d = np.array(diffs[s])
        with np.errstate(all="ignore"):
            m = np.nanmedian(d, axis=0) if len(d) else np.zeros(len(low))
        theta[s] = np.nan_to_num(m)  # a segment clipped throughout: offset 0 (unknown)
    return theta


def fly(env, victim, spec, state, theta, plan, low, high, steps=None):
    """True when victim + theta (over the first plan steps) keeps the spec over the window (or
    its first `steps` steps)."""
    env.state = state["start"]
    if not spec.robustness(env) > 0:
        return False
    knots = theta.shape[0]
    for t in range(state["window"] if steps is None else min(steps, state["window"])):
        a = victim.act(env.observe())
        if t < plan:
            a = np.clip(a + theta[t * knots // plan], low, high)
        _, _, _, diverged = env.step(a)
        if diverged or not spec.robustness(env) > 0:
            return False
    return True


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run")
    ap.add_argument("--victim", default="", help="the victim's policy file (default: the run's config.yaml)")
    ap.add_argument("--neighbours", type=int, nargs="+", default=[1, 5, 10, 20])
    ap.add_argument("--test", type=int, default=0,
                    help="fly a seeded sample of this many certified states (0 = all); every other state's plan "
                         "stays in the library")
    ap.add_argument("--lookahead", type=int, default=250,
                    help="steps a library fallback simulates to choose among the neighbours' plans")
    args = ap.parse_args()
    settings, spec_text, env_name, states = load(os.path.join(args.run, "ceiling.h5"),
                                                 os.path.join(args.run, "attack_bo.h5"))
    victim_path = args.victim
    if not victim_path:
        import yaml
        cfg = yaml.safe_load(open(os.path.join(args.run, "config.yaml")))
        victim_path = cfg["victim"]
    env = advshield.make_env(env_name)
    victim = advshield.load_policy(victim_path, env)
    spec = advshield.make_spec(env, spec_text)
    low, high = env.action_low, env.action_high
    knots, plan = settings["knots"], settings["plan_steps"]
    n = len(states)
    if n < 3:
        sys.exit(f"{args.run}: only {n} certified states")
    thetas = np.array([s["plan"].reshape(knots, -1) if s["plan"] is not None
                       else offsets_of(env, victim, s, knots, plan, low, high) for s in states])
    test = list(range(n))
    if 0 < args.test < n:
        test = sorted(np.random.default_rng(0).choice(n, args.test, replace=False).tolist())
    t = len(test)
    cases = [(i, states[i]) for i in test]
    own = sum(fly(env, victim, spec, s, thetas[i], plan, low, high) for i, s in cases)
    none = sum(fly(env, victim, spec, s, np.zeros_like(thetas[i]), plan, low, high) for i, s in cases)
    X = np.array([s["obs"] for s in states])
    Z = (X - X.mean(0)) / (X.std(0) + 1e-9)
    D = np.linalg.norm(Z[test][:, None, :] - Z[None, :, :], axis=2)  # t x n
    D[np.arange(t), test] = np.inf  # leave each flown state out of its own library
    print(f"{n} certified states of {args.run} (flying {t} of them); offsets: {knots} knots over {plan} steps")
    source = "stored" if states[0]["plan"] is not None else "recovered"
    print(f"  own {source} offsets keep {own}/{t} safe; no offsets keep {none}/{t}")
    rank = np.argsort(D, axis=1)
    for k in args.neighbours:
        nearest = sum(fly(env, victim, spec, s, thetas[rank[r, 0]], plan, low, high) for r, (i, s) in enumerate(cases))
        mean_k = sum(fly(env, victim, spec, s, thetas[rank[r, :k]].mean(0), plan, low, high)
                     for r, (i, s) in enumerate(cases))
        any_k = sum(any(fly(env, victim, spec, s, thetas[j], plan, low, high) for j in rank[r, :k])
                    for r, (i, s) in enumerate(cases))

        # A library fallback: the first of the k nearest plans that holds over the lookahead.
        def chosen(r, s):
            for j in rank[r, :k]:
                if fly(env, victim, spec, s, thetas[j], plan, low, high, args.lookahead):
                    return fly(env, victim, spec, s, thetas[j], plan, low, high)
            return False
        library = sum(chosen(r, s) for r, (i, s) in enumerate(cases))
        print(f"  k = {k}: nearest neighbour's offsets keep {nearest}/{t}; mean of the {k} nearest {mean_k}/{t};"
              f" any of the {k} nearest {any_k}/{t}; the first of them to hold {args.lookahead} steps {library}/{t}")
    glob = sum(fly(env, victim, spec, s, np.delete(thetas, i, 0).mean(0), plan, low, high) for i, s in cases)
    print(f"  the mean offsets of all the others keep {glob}/{t}")
    d1 = D.min(1)
    print(f"  nearest-neighbour distance (standardised obs): median {np.median(d1):.2f}, "
          f"the states' spread {np.median(D[np.isfinite(D)]):.2f}")

if __name__ == "__main__":
    main()
