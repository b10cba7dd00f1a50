#!/bin/bash
# Trains and evaluates the victims of zoo/ (see zoo/README.md).
# usage: zoo/train.sh [NAME...]   (default: all, in the order below); run from the repo root.
# Checkpoints, logs and the growing learning curve go to runs/zoo/; the finished policy,
# curve and evaluation to zoo/NAME/.
set -euo pipefail
BIN=${BIN:-build/bin/advshield}
declare -A STEPS=(
  [pendulum-ppo]=200000 [pendulum-ddpg]=30000
  [car-platoon-4-ppo]=300000 [car-platoon-4-ddpg]=250000
  [car-platoon-8-ppo]=1000000 [car-platoon-8-ddpg]=160000
  [helicopter-ppo]=300000 [helicopter-ddpg]=50000
  [hopper-ppo]=2000000 [hopper-sac]=1000000 [hopper-td3]=1000000 [hopper-trpo]=1000000 [hopper-a2c]=1000000
  [half-cheetah-ppo]=1000000 [half-cheetah-trpo]=1000000 [half-cheetah-a2c]=1000000
  [ant-ppo]=1000000 [ant-trpo]=1000000 [ant-a2c]=1000000
  [f16-gcas-ppo]=600000
  [half-cheetah-td3]=1000000 [half-cheetah-ddpg]=1000000 [half-cheetah-sac]=1000000 [ant-td3]=1000000 [ant-sac]=1000000 [humanoid-sac]=1000000)
# Victims that start from a behaviour-cloned teacher (NAME/bc.yaml, 200k steps of teacher data)
# or from a committed policy (INIT), and train with extra env options.
declare -A TEACHER=([f16-gcas-ppo]=lqr)
declare -A INIT=([hopper-ppo]=zoo/hopper-ppo/stage1.policy)
declare -A ENVOPT=([f16-gcas-ppo]=reward=survive [hopper-ppo]=health=paper [hopper-sac]=health=paper [hopper-td3]=health=paper [hopper-trpo]=health=paper [hopper-a2c]=health=paper
  [half-cheetah-ppo]=health=paper,fall_penalty=500 [half-cheetah-trpo]=health=paper,fall_penalty=500 [half-cheetah-a2c]=health=paper
  [ant-ppo]=health=paper [ant-trpo]=health=paper,fall_penalty=100 [ant-a2c]=health=paper
  [half-cheetah-td3]=health=paper [half-cheetah-ddpg]=health=paper [half-cheetah-sac]=health=paper [ant-td3]=health=paper [ant-sac]=health=paper [humanoid-sac]=health=paper)
# Baseline controller evaluated after the victim (envs without an LQR use the zero controller).
declare -A BASELINE=([hopper]=zero [half-cheetah]=zero [ant]=zero [humanoid]=zero)
ORDER="pendulum-ppo pendulum-ddpg car-platoon-4-ppo car-platoon-4-ddpg car-platoon-8-ppo car-platoon-8-ddpg helicopter-ppo helicopter-ddpg hopper-ppo hopper-sac hopper-td3 hopper-trpo hopper-a2c f16-gcas-ppo half-cheetah-td3 half-cheetah-ddpg half-cheetah-sac half-cheetah-ppo half-cheetah-trpo half-cheetah-a2c ant-td3 ant-sac ant-ppo ant-trpo ant-a2c humanoid-sac"
mkdir -p runs/zoo
for name in ${@:-$ORDER}; do
  algo=${name##*-}
  env=${name%-*}
  dir=zoo/$name
  resume=""
  [ -f runs/zoo/$name.policy.ckpt ] && resume="--resume"
  init=()
  if [ -n "${TEACHER[$name]:-}" ]; then
    echo "== $name: $BIN train --env $env --algo bc --teacher ${TEACHER[$name]} --steps 200000 --seed 0"
    $BIN train --env "$env" --algo bc --teacher "${TEACHER[$name]}" --steps 200000 --seed 0 --config "$dir/bc.yaml" \
      --out "runs/zoo/$name.bc.policy" --curve "$dir/bc-curve.csv" | tail -1
    init=(--init "runs/zoo/$name.bc.policy")
  elif [ -n "${INIT[$name]:-}" ]; then
    init=(--init "${INIT[$name]}")
  fi
  envopt=()
  [ -n "${ENVOPT[$name]:-}" ] && envopt=(--env-opt "${ENVOPT[$name]}")
  curve="runs/zoo/$name.curve.csv"  # copied into zoo/ only when the training has finished
  # A run started before the curve moved to runs/zoo/ kept it in zoo/NAME/: resume from there.
  if [ -n "$resume" ] && [ ! -f "$curve" ] && [ -f "$dir/curve.csv" ]; then cp "$dir/curve.csv" "$curve"; fi
  echo "== $name: $BIN train --env $env ${envopt[*]} --algo $algo ${init[*]} --steps ${STEPS[$name]} --seed 0 $resume"
  $BIN train --env "$env" "${envopt[@]}" --algo "$algo" "${init[@]}" --steps "${STEPS[$name]}" --seed 0 \
    --config "$dir/config.yaml" --out "runs/zoo/$name.policy" --curve "$curve" $resume \
    | tee "runs/zoo/$name.log" | tail -1
  cp "runs/zoo/$name.policy" "$dir/$name.policy"
  cp "$curve" "$dir/curve.csv"
  for p in "$dir/$name.policy" "${BASELINE[$env]:-lqr}"; do
    $BIN rollout --env "$env" --policy "$p" --episodes 1000 --seed 1 --threads 1 --quiet | tail -3
  done > "$dir/eval.txt"
  cat "$dir/eval.txt"
done
