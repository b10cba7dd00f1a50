# hopper-td3-dagger-library-r10.yaml with a teacher that, of the stored plans that hold, flies
# the one with the smallest offsets (aux.library_search_pick: smallest) instead of the nearest:
# the plan library's form of the smallest-correction rule that made the Hopper PPO student
# better (hopper-ppo-dagger-smallest), so that nearby states get similar labels. Otherwise the
# r10 row: the search32x5-from-victim library as the teacher at each hand-over, 10 rounds of
# 30,000 steps, the student started as the victim. Every stage before the fallback is the
# plan-library row's, so it runs on a copy of that run directory:
#   cp -r runs/hopper-td3-plan-library runs/hopper-td3-dagger-library-r10-smallest
#   advshield run configs/hopper-td3-dagger-library-r10-smallest.yaml --out runs/hopper-td3-dagger-library-r10-smallest
name: hopper-td3-dagger-library-r10-smallest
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
  algo: dagger
  teacher: ../runs/hopper-td3-random-ceiling-all/ceiling.h5
  mpc_horizon: 250    # the teacher: look-ahead of each checked plan
  mpc_samples: 16     # stored plans tried, nearest first
  library_search_samples: 32
  library_search_iterations: 5
  library_search_start: victim
  library_search_pick: smallest   # of the stored plans that hold, the one with the smallest offsets
  init: ../zoo/hopper-td3/hopper-td3.policy
  dagger_rounds: 10
  start_states: perturbed
  steps: 30000
  hyper:
    hidden: [64, 64]
    activation: relu
    normalize_obs: false
    learning_rate: 1.0e-3
    n_epochs: 300
    action_noise: 0.05
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: ceiling
