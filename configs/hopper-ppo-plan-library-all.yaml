# configs/hopper-ppo-plan-library.yaml with a denser library: the 1351 certified plans of a
# ceiling of all 2533 unsafe states of the random attack (the library there has 534 of 1000),
# made with
#   advshield ceiling --env hopper --policy zoo/hopper-ppo/hopper-ppo.policy \
#     --attack runs/hopper-ppo-plan-library/attack_random.h5 --seed 5 \
#     --out runs/hopper-ppo-random-ceiling-all
# The stages before aux are those of hopper-ppo-plan-library (copy its directory with its
# manifest to reuse them).
name: hopper-ppo-plan-library-all
env: hopper
victim: ../zoo/hopper-ppo/hopper-ppo.policy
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
  policy: ../runs/hopper-ppo-random-ceiling-all/ceiling.h5
  mpc_horizon: 250    # look-ahead of each checked plan
  mpc_samples: 16     # stored plans tried, nearest first
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: ceiling
