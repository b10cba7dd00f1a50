# hopper-td3-plan-library-search32x5.yaml, but every stored plan and the search where none holds
# is checked up to the episode's end (a 1000-step look-ahead, which stops at the horizon), and the search
# starts from the best candidate, then from the victim alone (aux.library_search_start).
# Every other stage is the plan-library row's, so it runs on a copy of that run directory:
#   cp -r runs/hopper-td3-plan-library runs/hopper-td3-plan-library-search32x5-look1000-from-both
#   advshield run configs/hopper-td3-plan-library-search32x5-look1000-from-both.yaml --out runs/hopper-td3-plan-library-search32x5-look1000-from-both
name: hopper-td3-plan-library-search32x5-look1000-from-both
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
  mpc_horizon: 1000   # look-ahead of each checked plan: to the episode's end
  mpc_samples: 16     # stored plans tried, nearest first
  library_search_samples: 32     # where none holds: the ceiling's budget, 32 plans per iteration
  library_search_iterations: 5
  library_search_start: both    # from the best candidate, then from the victim alone
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: ceiling
