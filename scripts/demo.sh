#!/usr/bin/env bash
# Installs dependencies, builds advshield and runs the main job: the whole pipeline of the
# paper (attacks, detector, auxiliary policy, shield, evaluation, report) on the
# pendulum-ddpg benchmark, then on a pendulum victim with real adversarial states
# (docs/results.md explains why both). Prints each run's Table 1 row; about 5 minutes on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$(nproc)"
adv=./build/bin/advshield
for config in pendulum-ddpg pendulum-weak-lqr; do
  echo "== advshield run configs/$config.yaml  (report: runs/$config/report.md)"
  $adv run "configs/$config.yaml" --out "runs/$config"
done
