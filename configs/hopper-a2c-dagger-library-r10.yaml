# hopper-a2c-dagger-library.yaml with 10 rounds of 30,000 steps (its 3 rounds label only 1498 states).
# A network fallback distilled from the A2C Hopper victim's plan library (docs/fallbacks.md
# "DAgger"): the teacher is hopper-a2c-plan-library-search32x5-from-victim's library (the victim,
# then the 16 nearest stored plans over 250 steps, then the ceiling's 32 x 5 search from the
# victim where none holds; 128 of its 131 certified states kept), labelling the states where the
# shield hands over, 3 rounds of 15,000 steps from perturbed attack states, as
# hopper-td3-dagger-library. The student starts as the victim (64-64 tanh, observations
# normalised) and is fitted to convergence. It is replayed on the states the ceiling certified.
# Every stage before the fallback is the plan-library row's, so it runs on a copy of that run
# directory:
#   cp -r runs/hopper-a2c-plan-library-search32x5-from-victim runs/hopper-a2c-dagger-library-r10
#   advshield run configs/hopper-a2c-dagger-library-r10.yaml --out runs/hopper-a2c-dagger-library-r10
name: hopper-a2c-dagger-library-r10
env: hopper
victim: ../zoo/hopper-a2c/hopper-a2c.policy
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
  teacher: ../runs/hopper-a2c-random-ceiling-all/ceiling.h5
  mpc_horizon: 250    # the teacher: look-ahead of each checked plan
  mpc_samples: 16     # stored plans tried, nearest first
  library_search_samples: 32
  library_search_iterations: 5
  library_search_start: victim
  init: ../zoo/hopper-a2c/hopper-a2c.policy
  dagger_rounds: 10
  start_states: perturbed
  steps: 30000
  hyper:
    hidden: [64, 64]
    activation: tanh
    normalize_obs: true
    learning_rate: 1.0e-3
    n_epochs: 300
    action_noise: 0.05
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: recoverable
