# half-cheetah-ppo.yaml with a plan library that searches where no stored plan holds
# (docs/fallbacks.md "Plan library") instead of the TRPO auxiliary policy, which costs 28% of the return at C = 0.
# The library is a sampling ceiling of the run's random attack (37 unsafe states; none of them
# is replayed), and at a hand-over where neither the victim nor a
# stored plan holds for 250 steps, a search of 16 x 2 plans from the plant's state. Made in
# three steps, reusing the attacks, ceiling and detector of the half-cheetah-ppo run:
#   advshield ceiling --env half-cheetah --policy zoo/half-cheetah-ppo/half-cheetah-ppo.policy \
#     --attack runs/half-cheetah-ppo/attack_random.h5 --seed 5 --out runs/half-cheetah-ppo-random-ceiling
#   cp -r runs/half-cheetah-ppo runs/half-cheetah-ppo-plan-library
#   advshield run configs/half-cheetah-ppo-plan-library.yaml
# Evaluated as the Hopper plan-library rows: the ceiling's states, 50 paired episodes, no C
# sweep and no re-attack (each choice simulates up to 17 plans of 250 steps).
name: half-cheetah-ppo-plan-library
env: half-cheetah
victim: ../zoo/half-cheetah-ppo/half-cheetah-ppo.policy
seed: 0
attack:
  eps: 0.02
  safe_start_only: true    # perturbed states must satisfy the spec (docs/pipeline.md)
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
  fractions: [0.2]         # BO re-attacks on the top 20% of dims by forest MDI
detector:
  kind: mlp
  data: [bo, random]
aux:
  policy: ../runs/half-cheetah-ppo-random-ceiling/ceiling.h5
  mpc_horizon: 250               # look-ahead of each checked plan
  mpc_samples: 16                # stored plans tried, nearest first
  library_search_samples: 16     # where none holds: a search of 16 plans per iteration
  library_search_iterations: 2
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: ceiling
