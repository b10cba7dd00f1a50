# hopper-td3-plan-library.yaml with a search where no stored plan holds (docs/fallbacks.md
# "Plan library"): at a hand-over where neither the victim nor any of the 16 nearest stored
# plans holds for 250 steps, the ceiling's search from the plant's state, 16 plans per iteration
# for 2 iterations, warm-started from the best candidate. Every other stage is the plan-library
# row's, so it runs on a copy of that run directory (with its manifest):
#   cp -r runs/hopper-td3-plan-library runs/hopper-td3-plan-library-search
#   advshield run configs/hopper-td3-plan-library-search.yaml --out runs/hopper-td3-plan-library-search
name: hopper-td3-plan-library-search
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
  library_search_samples: 16     # where none holds: a search of 16 plans per iteration
  library_search_iterations: 2
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: ceiling
