#!/bin/bash
# Attack rate against the fraction of dims kept (the forest's top P% after a stage-1 attack on
# every filtered dim), for random search, GP-EI and TuRBO-1, on one victim: the figure of
# docs/results.md "Attacks in high dimensions". Each point is an `advshield attack --features
# top-pct:P` run with the same seed; P = 100 is the plain attack.
# usage: scripts/dims_sweep.sh NAME ENV EPS [STRIDE] [SAMPLES]   (from the repo root; BIN= picks
#        the binary, PCTS= the percentages, default "10 20 30 50 75 100", METHODS= the methods run,
#        default "random bo turbo": two runs with disjoint METHODS use both cores, and the one
#        that finishes last writes the summary). Writes
#        runs/dims-sweep/NAME/{METHOD-P/, sweep.dat, sweep.gp, sweep.png}.
set -euo pipefail
BIN=${BIN:-build/bin/advshield}
name=$1 env=$2 eps=$3 stride=${4:-10} samples=${5:-10000}
PCTS=${PCTS:-10 20 30 50 75 100}
out=runs/dims-sweep/$name
mkdir -p "$out"
for m in ${METHODS:-random bo turbo}; do
  for p in $PCTS; do
    dir=$out/$m-$p
    [ -f "$dir/metrics.json" ] && continue
    features=()
    [ "$p" != 100 ] && features=(--features "top-pct:$p")
    $BIN attack --env "$env" --env-opt health=paper --policy "zoo/$name/$name.policy" --method "$m" --eps "$eps" \
      --stride "$stride" --samples "$samples" "${features[@]}" --seed 0 --threads 1 --quiet --out "$dir.tmp" > /dev/null
    mv "$dir.tmp" "$dir"
  done
done
for m in random bo turbo; do
  for p in $PCTS; do
    [ -f "$out/$m-$p/metrics.json" ] || { echo "dims_sweep.sh: $out/$m-$p not done yet; the summary waits for every method"; exit 0; }
  done
done
/usr/bin/python3 - "$out" $PCTS <<'PY'
import json, sys
out, pcts = sys.argv[1], [int(p) for p in sys.argv[2:]]
with open(f"{out}/sweep.dat", "w") as f:
    f.write("# percent_kept dims random random_lo random_hi gp_ei lo hi turbo lo hi (rates in %)\n")
    for p in pcts:
        row = [str(p)]
        for m in ("random", "bo", "turbo"):
            j = json.load(open(f"{out}/{m}-{p}/metrics.json"))
            a = j["attack_random" if m == "random" else "attack_bo"]
            if m == "random":
                row.append(str(len(a["filter"])))
            row += [f"{100 * a['rate']:.4f}", f"{100 * a['ci95'][0]:.4f}", f"{100 * a['ci95'][1]:.4f}"]
        f.write(" ".join(row) + "\n")
PY
cat > "$out/sweep.gp" <<GP
set terminal pngcairo size 800,500
set output "$out/sweep.png"
set title "$name: attack rate against the fraction of dims kept (eps $eps)"
set xlabel "dims kept (% of the filter, forest's top)"
set ylabel "unsafe rollouts (%)"
set key top left
set xrange [0:105]
plot "$out/sweep.dat" u 1:3:4:5 w yerrorlines t "random search", \
     "" u 1:6:7:8 w yerrorlines t "GP-EI", \
     "" u 1:9:10:11 w yerrorlines t "TuRBO-1"
GP
gnuplot "$out/sweep.gp" && echo "wrote $out/sweep.png"
