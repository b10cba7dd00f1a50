# hopper-ppo-eps0.001-plan-library.yaml, but every stored plan and the search where none holds
# is checked up to the episode's end (a 1000-step look-ahead, which stops at the horizon), and the
# search starts from the best candidate, then from the victim (aux.library_search_start).
# Every other stage is that row's, so it runs on a copy of its run directory (with its manifest):
#   cp -r runs/hopper-ppo-eps0.001-plan-library runs/hopper-ppo-eps0.001-plan-library-look1000-from-both
#   advshield run configs/hopper-ppo-eps0.001-plan-library-look1000-from-both.yaml --out runs/hopper-ppo-eps0.001-plan-library-look1000-from-both
name: hopper-ppo-eps0.001-plan-library-look1000-from-both
env: hopper
victim: ../zoo/hopper-ppo/v1.policy
seed: 0
attack:
  eps: 0.001
  safe_start_only: true    # perturbed states must satisfy the spec (docs/pipeline.md)
random:
  samples: 10000
bo:
  stride: 10
  calls: 40
  initial: 10
ceiling:
  max_states: 200          # a seeded sample of the unsafe BO states: the sampling search costs up to
                           # samples x iterations rollouts per state (docs/ceiling.md)
features:
  enabled: true
  fractions: [0.2]         # BO re-attacks on the top 20% of dims by forest MDI
detector:
  kind: mlp
  data: [bo, random]
aux:
  policy: ../runs/hopper-ppo-eps0.001-random-ceiling/ceiling.h5
  mpc_horizon: 1000              # look-ahead of each checked plan: to the episode's end
  mpc_samples: 16                # stored plans tried, nearest first
  library_search_samples: 16     # where none holds: a search of 16 plans per iteration
  library_search_iterations: 2
  library_search_start: both
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: ceiling
