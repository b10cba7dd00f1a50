# ant-trpo-eps0.15-plan-library.yaml with the search of
# hopper-td3-plan-library-search32x5-from-victim.yaml where no stored plan holds: the ceiling's
# budget (32 x 5 plans) started from the victim, as the ceiling's search starts. The 16 x 2
# search of the first library row lost 10 of the 198 certified states, each after the fallback
# had flown every step from the hand-over. Every other stage is the plan-library row's, so it
# runs on a copy of that run directory:
#   cp -r runs/ant-trpo-eps0.15-plan-library runs/ant-trpo-eps0.15-plan-library-search32x5-from-victim
#   advshield run configs/ant-trpo-eps0.15-plan-library-search32x5-from-victim.yaml --out runs/ant-trpo-eps0.15-plan-library-search32x5-from-victim
name: ant-trpo-eps0.15-plan-library-search32x5-from-victim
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
  library_search_samples: 32     # where none holds: the ceiling's budget, 32 plans per iteration
  library_search_iterations: 5
  library_search_start: victim   # from zero offsets, as the ceiling's search starts
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: ceiling
