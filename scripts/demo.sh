#!/usr/bin/env bash
# Installs dependencies, builds advshield and runs the main job: the paper's attack pipeline
# on the pendulum (a weakened LQR victim), random attack against BO attack at the same budget.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$(nproc)"
adv=./build/bin/advshield
out=runs/demo-pendulum
echo "== victim 0.35*lqr on pendulum: safe fraction from 1000 initial states"
$adv rollout --env pendulum --policy '0.35*lqr' --episodes 1000 --seed 0 --threads 0 --quiet | tail -n 2
echo "== random attack, eps 0.08, 8000 samples"
$adv attack --env pendulum --policy '0.35*lqr' --method random --eps 0.08 --samples 8000 --seed 1 --threads 0 --out "$out" | grep -E "unsafe|wrote"
echo "== BO attack, eps 0.08, 200 states x 40 calls"
$adv attack --env pendulum --policy '0.35*lqr' --method bo --eps 0.08 --seed 1 --threads 0 --out "$out" | grep -E "unsafe|wrote"
