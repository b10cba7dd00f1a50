# hopper-td3-plan-library-search32x5.yaml with a 500-step look-ahead instead of 250 (docs/fallbacks.md
# "Plan library"): a stored plan is flown only when it holds for 500 steps from the plant's state,
# and where none does the search (32 plans per iteration, 5 iterations) checks 500 steps too.
# Two of the 31 certified states were lost at 250 steps by plans that held for 250 steps and
# fell later. Every other stage is the plan-library row's, so it runs on a copy of that run
# directory (with its manifest):
#   cp -r runs/hopper-td3-plan-library runs/hopper-td3-plan-library-search32x5-look500
#   advshield run configs/hopper-td3-plan-library-search32x5-look500.yaml --out runs/hopper-td3-plan-library-search32x5-look500
name: hopper-td3-plan-library-search32x5-look500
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
  mpc_horizon: 500    # look-ahead of each checked plan and of the search
  mpc_samples: 16     # stored plans tried, nearest first
  library_search_samples: 32     # where none holds: the ceiling's budget, 32 plans per iteration
  library_search_iterations: 5
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: ceiling
