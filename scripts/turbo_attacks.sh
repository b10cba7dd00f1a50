#!/bin/bash
# GP-EI against TuRBO-1 as the BO attack's optimiser (docs/bo.md "TuRBO-1"): the two-stage
# attack (all filtered dims, then the forest's top 20%) on each victim, same seed, same budget
# (every 10th nominal state, or the victim's own stride, 40 calls). Rates:
# scripts/turbo_attacks.sh --table.
# usage: scripts/turbo_attacks.sh [--table] [NAME...]   (from the repo root; BIN= picks the binary;
# NAMEs pick victims of the list below, default all)
set -euo pipefail
BIN=${BIN:-build/bin/advshield}
OUT=runs/turbo-attacks
# name:env:eps[:stride[:dims]] (the Humanoid's 1000-step rollouts cost 5x Hopper's: every 25th
# state). A name VICTIM@TAG runs zoo/VICTIM at another eps. dims 'all' attacks all filtered dims
# only (one stage), instead of all dims and then the forest's top 20%.
# ant-trpo@0.15: the Ant victim is hardly attackable at the paper's 0.0075 (docs/results.md
# "Ant"); 0.15 is where its random attack rate rises (3.1%): all dims, every 20th state (the
# first run), and ant-trpo@0.15-s10 as the other victims (every 10th, all dims then top 20%).
VICTIMS="hopper-ppo:hopper:0.11 hopper-sac:hopper:0.11 hopper-td3:hopper:0.11
half-cheetah-sac:half-cheetah:0.02 half-cheetah-td3:half-cheetah:0.02 half-cheetah-trpo:half-cheetah:0.02
half-cheetah-ppo:half-cheetah:0.02 humanoid-sac:humanoid:0.001:25 ant-trpo:ant:0.0075
ant-trpo@0.15:ant:0.15:20:all ant-trpo@0.15-s10:ant:0.15"
TABLE=""
[ "${1:-}" = "--table" ] && { TABLE=1; shift; }
if [ $# -gt 0 ]; then
  picked=""
  for name in "$@"; do
    v=$(tr ' ' '\n' <<< "$VICTIMS" | grep "^$name:" || true)
    [ -n "$v" ] || { echo "turbo_attacks.sh: no victim '$name' in the list (names: $(tr ' ' '\n' <<< "$VICTIMS" | cut -d: -f1 | tr '\n' ' '))" >&2; exit 2; }
    picked="$picked $v"
  done
  VICTIMS=$picked
fi
if [ -n "$TABLE" ]; then
  /usr/bin/python3 - "$OUT" $VICTIMS <<'PY'
import json, sys
out, victims = sys.argv[1], sys.argv[2:]
print("| victim | eps | dims (all / top 20%) | GP-EI, all dims | TuRBO, all dims | GP-EI, top 20% | TuRBO, top 20% |")
print("|---|---|---|---|---|---|---|")
def cell(m):
    lo, hi = m["ci95"]
    return f"{100 * m['rate']:.2f}% ({m['unsafe']}/{m['evaluations']}) [{100 * lo:.2f}%, {100 * hi:.2f}%]"
for v in victims:
    name, env, eps = v.split(":")[:3]
    try:
        ms = {k: json.load(open(f"{out}/{name}-{k}/metrics.json")) for k in ("bo", "turbo")}
    except FileNotFoundError:
        continue
    if "attack_bo_all_dims" in ms["bo"]:
        dims = f"{len(ms['bo']['attack_bo_all_dims']['filter'])} / {len(ms['bo']['attack_bo']['filter'])}"
        cells = [cell(ms[k][s]) for s in ("attack_bo_all_dims", "attack_bo") for k in ("bo", "turbo")]
    else:  # one stage over all dims
        dims = f"{len(ms['bo']['attack_bo']['filter'])} / —"
        cells = [cell(ms[k]["attack_bo"]) for k in ("bo", "turbo")] + ["—", "—"]
    print(f"| {name} | {eps} | {dims} | " + " | ".join(cells) + " |")
PY
  exit 0
fi
mkdir -p "$OUT"
for v in $VICTIMS; do
  IFS=: read -r name env eps stride dims <<< "$v"
  victim=${name%@*}
  features=(--features top-pct:20)
  [ "${dims:-}" = all ] && features=()
  for m in bo turbo; do
    [ -f "$OUT/$name-$m/metrics.json" ] && continue
    echo "== $name $m"
    $BIN attack --env "$env" --env-opt health=paper --policy "zoo/$victim/$victim.policy" --method "$m" --eps "$eps" \
      --stride "${stride:-10}" "${features[@]}" --seed 0 --threads 1 --quiet --out "$OUT/$name-$m.tmp" | tail -3
    mv "$OUT/$name-$m.tmp" "$OUT/$name-$m"
  done
done
