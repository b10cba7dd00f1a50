# hopper-td3-plan-library-search32x5-from-victim.yaml, but the library chooses afresh at every
# shielded step and flies the first step of its choice (aux.library_search_replan: every-step,
# a receding horizon) instead of flying a chosen plan to its end: the controller that
# hopper-td3-dagger-library-r10-replan's student imitates, measured on its own. Session 24
# stopped it after 3 of its 200 states (0.015 states/s on a shared core, about 4 hours in all):
# a choice with the search at every shielded step is too costly to replay. Every other
# stage is the plan-library row's, so it runs on a copy of that run directory:
#   cp -r runs/hopper-td3-plan-library runs/hopper-td3-plan-library-search32x5-from-victim-replan
#   advshield run configs/hopper-td3-plan-library-search32x5-from-victim-replan.yaml --out runs/hopper-td3-plan-library-search32x5-from-victim-replan
name: hopper-td3-plan-library-search32x5-from-victim-replan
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
  library_search_replan: every-step   # choose afresh at every shielded step
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: ceiling
