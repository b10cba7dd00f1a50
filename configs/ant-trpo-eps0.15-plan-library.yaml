# ant-trpo-eps0.15.yaml with a plan library instead of the TRPO auxiliary policy
# (docs/fallbacks.md "Plan library"), as the HalfCheetah plan-library rows: the certified plans
# of a sampling ceiling of the run's random attack (313 unsafe states; none of them is
# replayed), the victim then the 16 nearest plans checked for 250 steps at a hand-over, and
# where none holds a search of 16 x 2 plans from the plant's state. Made in three steps,
# reusing the attacks, ceiling and detector of the ant-trpo-eps0.15 run:
#   advshield ceiling --env ant --policy zoo/ant-trpo/ant-trpo.policy \
#     --attack runs/ant-trpo-eps0.15/attack_random.h5 --seed 5 --out runs/ant-trpo-eps0.15-random-ceiling
#   cp -r runs/ant-trpo-eps0.15 runs/ant-trpo-eps0.15-plan-library
#   advshield run configs/ant-trpo-eps0.15-plan-library.yaml
# Evaluated on the ceiling's states with 50 paired episodes, no C sweep and no re-attack (each
# choice simulates up to 17 plans of 250 steps).
name: ant-trpo-eps0.15-plan-library
env: ant
victim: ../zoo/ant-trpo/ant-trpo.policy
seed: 0
attack:
  eps: 0.15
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
  policy: ../runs/ant-trpo-eps0.15-random-ceiling/ceiling.h5
  mpc_horizon: 250               # look-ahead of each checked plan
  mpc_samples: 16                # stored plans tried, nearest first
  library_search_samples: 16     # where none holds: a search of 16 plans per iteration
  library_search_iterations: 2
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: ceiling
