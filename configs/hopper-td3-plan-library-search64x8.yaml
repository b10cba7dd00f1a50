# hopper-td3-plan-library-search32x5.yaml with a larger search where no stored plan holds: 64
# plans per iteration for 8 iterations (3.2x the ceiling's budget). The 32 x 5 search lost two
# of the 31 certified states (eval indices 2257 and 3478), also with a 500-step look-ahead.
# Every other stage is the plan-library row's, so it runs on a copy of that run directory (with
# its manifest):
#   cp -r runs/hopper-td3-plan-library runs/hopper-td3-plan-library-search64x8
#   advshield run configs/hopper-td3-plan-library-search64x8.yaml --out runs/hopper-td3-plan-library-search64x8
name: hopper-td3-plan-library-search64x8
env: hopper
victim: ../zoo/hopper-td3/hopper-td3.policy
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
  policy: ../runs/hopper-td3-random-ceiling-all/ceiling.h5
  mpc_horizon: 250    # look-ahead of each checked plan
  mpc_samples: 16     # stored plans tried, nearest first
  library_search_samples: 64     # where none holds: twice the ceiling's budget per iteration
  library_search_iterations: 8
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: ceiling
