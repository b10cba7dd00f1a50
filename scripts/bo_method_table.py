#!/usr/bin/env python3
"""Markdown table of `advshield bench bo --json` outputs: best value and CPU per method.

usage: scripts/bo_method_table.py DIR   (DIR holds FUNCTION-METHOD.json files)
"""
import json
import pathlib
import sys


def main():
    d = pathlib.Path(sys.argv[1])
    rows = {}
    for p in sorted(d.glob("*.json")):
        fn, method = p.stem.rsplit("-", 1)
        rows.setdefault(fn, {})[method] = json.loads(p.read_text())
    print("| function | d | method | median best | [q25, q75] | median CPU s | [q25, q75] |")
    print("|---|---|---|---|---|---|---|")
    for fn, by in rows.items():
        for method in ("bo", "turbo", "random"):
            if method not in by:
                continue
            j = by[method]
            b, c = j["best"], j["cpu_seconds"]
            name = {"bo": "GP-EI", "turbo": "TuRBO-1", "random": "random search"}[method]
            print(f"| {fn} | {j['dim']} | {name} | {b['median']:.6g} | [{b['q25']:.6g}, {b['q75']:.6g}] "
                  f"| {c['median']:.4f} | [{c['q25']:.4f}, {c['q75']:.4f}] |")


if __name__ == "__main__":
    main()
