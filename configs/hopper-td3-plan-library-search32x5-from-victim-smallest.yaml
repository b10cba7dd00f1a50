# hopper-td3-plan-library-search32x5-from-victim.yaml, but of the stored plans that hold, the
# library flies the one with the smallest offsets (aux.library_search_pick: smallest): the
# teacher of hopper-td3-dagger-library-r10-smallest, measured on its own. Every other stage is
# the plan-library row's, so it runs on a copy of that run directory:
#   cp -r runs/hopper-td3-plan-library runs/hopper-td3-plan-library-search32x5-from-victim-smallest
#   advshield run configs/hopper-td3-plan-library-search32x5-from-victim-smallest.yaml --out runs/hopper-td3-plan-library-search32x5-from-victim-smallest
name: hopper-td3-plan-library-search32x5-from-victim-smallest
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
  library_search_samples: 32     # where none holds: the ceiling's budget, 32 plans per iteration
  library_search_iterations: 5
  library_search_start: victim    # the search starts from the victim alone (as the ceiling's)
  library_search_pick: smallest   # of the stored plans that hold, the one with the smallest offsets
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: ceiling
