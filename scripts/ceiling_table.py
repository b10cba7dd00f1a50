#!/usr/bin/env python3
"""Prints the docs/results.md table of defense against the recoverability ceiling for run
directories of `advshield run`: benchmark, fallback, nominal margin, BO attack, ceiling,
defense success, defense of the recoverable, attack improvement, return change, interventions.
usage: scripts/ceiling_table.py runs/A runs/B ...
"""
import json
import os
import sys


def rate(r, lower_bound=False):
    if not r:
        return "—"
    lo, hi = r["ci95"]
    return f"{'≥ ' if lower_bound else ''}{100 * r['count'] / r['total']:.2f}% ({r['count']}/{r['total']}) [{100 * lo:.2f}%, {100 * hi:.2f}%]" if r["total"] else "n/a (0/0)"


REPLAYED = {"ceiling": " (ceiling's states)", "recoverable": " (recoverable states)"}


def fallback(m):
    aux = m.get("aux", {})
    if aux.get("algo") == "dagger":
        return f"DAgger from {aux.get('teacher')}"
    if aux.get("algo") == "plan-scorer":
        return f"plan scorer ({aux['scorer']['kind']}) over {aux['stored_plans']} plans, {aux['neighbours']} nearest"
    if "policy" in aux:
        policy = aux["policy"]
        return "plan library " + "/".join(policy.split("/")[-2:]) if policy.endswith(".h5") else policy.split("/")[-1]
    return f"RL ({aux.get('algo', '?')})" if aux else "—"


print("| benchmark | fallback | nominal margin | BO attack | ceiling | defense succ. | defense of recoverable | attack improvement | return change | interventions |")
print("|---|---|---|---|---|---|---|---|---|---|")
for d in sys.argv[1:]:
    m = json.load(open(os.path.join(d, "metrics.json")))
    c = m.get("ceiling", {})
    dc = m.get("defense_against_ceiling", {})
    ai = m.get("attack_improvement", {})
    perf = m.get("performance", {})
    margin = m["system"].get("nominal_margin")
    cells = [
        m["run"]["name"],
        fallback(m),
        f"{margin:.4g}" if isinstance(margin, (int, float)) else "—",
        rate(m["attacks"].get("bo")),
        rate(c.get("ceiling"), c.get("lower_bound", False)) if c else "not measured",
        rate(m.get("defense")) + REPLAYED.get(m.get("defense_states", "all"), ""),
        rate(dc.get("defense_of_recoverable")),
        f"{100 * ai['value']:.2f}% ({ai['u_original']} → {ai['u_shielded']})" if ai.get("value") is not None else "—",
        f"{100 * perf['relative_change']:+.2f}%" if "relative_change" in perf else "—",
        rate(perf.get("shielded", {}).get("interventions")),
    ]
    print("| " + " | ".join(cells) + " |")
