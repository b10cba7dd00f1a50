#!/usr/bin/env bash
# Installs dependencies, builds advshield and runs the main job.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$(nproc)"
# Demonstration until the attack pipeline lands: the LQR controller on the pendulum from
# 1000 initial states of the paper's initial set, with safety monitoring.
./build/bin/advshield rollout --env pendulum --policy lqr --episodes 1000 --seed 0 --threads 0 | tail -n 3
