# The whole pipeline on a user's system file: the attack, the exact ceiling, a forest
# detector and the builtin LQR as the fallback, at small budgets (about a minute on one
# core). Paths are relative to this file.
#   advshield run examples/linear/car-platoon-4-run.yaml --out runs/example-platoon
name: example-platoon-file
env: car-platoon-4.yaml
victim: ../../zoo/car-platoon-4-ddpg/car-platoon-4-ddpg.policy
seed: 0
attack:
  eps: "*"
  safe_start_only: true
random:
  samples: 2000
bo:
  stride: 100
  calls: 20
  initial: 8
  candidates: 1000
detector:
  kind: forest
  data: [bo, random]
aux:
  policy: lqr
evaluate:
  episodes: 100
  c_sweep: 3
  c_sweep_episodes: 50
