# The plan library of hopper-td3-plan-library-search32x5-from-victim.yaml around the A2C victim
# (docs/fallbacks.md "Plan library"): at a hand-over the shield checks the victim, then the 16
# nearest stored plans, each for 250 steps on a copy of the plant, and flies the first that
# holds; where none holds, the ceiling's own 32 x 5 search from the victim. The library is a
# sampling ceiling of 1000 seeded unsafe states of this run's random attack (the defense is replayed
# on the ceiling's 200 BO states). Made in three steps:
#   advshield run configs/hopper-a2c-plan-library-search32x5-from-victim.yaml --stop-after detector
#   advshield ceiling --env hopper --policy zoo/hopper-a2c/hopper-a2c.policy \
#     --attack runs/hopper-a2c-plan-library-search32x5-from-victim/attack_random.h5 --seed 5 --max-states 1000 \
#     --out runs/hopper-a2c-random-ceiling-all
#   advshield run configs/hopper-a2c-plan-library-search32x5-from-victim.yaml
name: hopper-a2c-plan-library-search32x5-from-victim
env: hopper
victim: ../zoo/hopper-a2c/hopper-a2c.policy
seed: 0
attack:
  eps: 0.11
  safe_start_only: true
random:
  samples: 10000
bo:
  stride: 10
  calls: 40
  initial: 10
ceiling:
  max_states: 200
features:
  enabled: true
  fractions: [0.2]
detector:
  kind: mlp
  data: [bo, random]
aux:
  policy: ../runs/hopper-a2c-random-ceiling-all/ceiling.h5
  mpc_horizon: 250
  mpc_samples: 16
  library_search_samples: 32
  library_search_iterations: 5
  library_search_start: victim
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: ceiling
