#!/bin/bash
# The margin of every victim in zoo/: over 1000 initial states (advshield rollout --seed 1, as
# zoo/README.md evaluates them), the smallest and the median of each episode's min L(phi).
# usage: scripts/victim_margins.sh [NAME...]   (default: every zoo/*/NAME.policy); prints a Markdown table
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-build/bin/advshield}
names=("$@")
if [ ${#names[@]} -eq 0 ]; then
  for p in zoo/*/; do n=$(basename "$p"); [ -f "zoo/$n/$n.policy" ] && names+=("$n"); done
fi
echo "| victim | safe (1000 initial states) | margin: min | margin: median |"
echo "|---|---|---|---|"
for n in "${names[@]}"; do
  env=${n%-*}
  out=$($BIN rollout --env "$env" --policy "zoo/$n/$n.policy" --episodes 1000 --seed 1 --threads "${THREADS:-1}" --quiet | tail -3)
  safe=$(echo "$out" | sed -n 's/^safe: \(.*\)  diverged.*/\1/p')
  min=$(echo "$out" | sed -n 's/^margin.*: min \([^,]*\), median \(.*\)/\1/p')
  med=$(echo "$out" | sed -n 's/^margin.*: min \([^,]*\), median \(.*\)/\2/p')
  echo "| \`$n\` | $safe | $min | $med |"
done
