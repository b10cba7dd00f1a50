# hopper-ppo-eps0.001-mpc-plan60.yaml with the plan library and a search where no stored plan
# holds (docs/fallbacks.md "Plan library") instead of the sampling MPC. The library is a
# sampling ceiling of the run's random attack (none of its states is replayed); at this eps it
# has few states, so the search does most of the work. Made in three steps:
#   advshield run configs/hopper-ppo-eps0.001-plan-library.yaml --stop-after detector
#   advshield ceiling --env hopper --policy zoo/hopper-ppo/v1.policy \
#     --attack runs/hopper-ppo-eps0.001-plan-library/attack_random.h5 --seed 5 \
#     --out runs/hopper-ppo-eps0.001-random-ceiling
#   advshield run configs/hopper-ppo-eps0.001-plan-library.yaml
name: hopper-ppo-eps0.001-plan-library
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
  mpc_horizon: 250               # look-ahead of each checked plan
  mpc_samples: 16                # stored plans tried, nearest first
  library_search_samples: 16     # where none holds: a search of 16 plans per iteration
  library_search_iterations: 2
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: ceiling
