# hopper-trpo-dagger-library.yaml with 10 rounds of 30,000 steps (about 7x its labelled states).
# A network fallback distilled from the best TRPO Hopper fallback (docs/fallbacks.md "DAgger"):
# the teacher is hopper-trpo-plan-library-search32x5-look1000-from-both's plan library (the
# victim, then the 16 nearest stored plans, each checked to the episode's end, then a 32 x 5
# search from the best candidate and from the victim where none holds), labelling the states
# where the shield hands over, 3 rounds of 15,000 steps from perturbed attack states, as
# hopper-td3-dagger-library. The student starts as the victim (64-64 tanh, observations
# normalised) and is fitted to convergence. It is replayed on the states the ceiling certified.
# Every stage before the fallback is the plan-library row's, so it runs on a copy of that run
# directory:
#   cp -r runs/hopper-trpo-plan-library-search32x5-from-victim runs/hopper-trpo-dagger-library-r10
#   advshield run configs/hopper-trpo-dagger-library-r10.yaml --out runs/hopper-trpo-dagger-library-r10
name: hopper-trpo-dagger-library-r10
env: hopper
victim: ../zoo/hopper-trpo/hopper-trpo.policy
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
  teacher: ../runs/hopper-trpo-random-ceiling-all/ceiling.h5
  mpc_horizon: 1000   # the teacher: every plan checked to the episode's end
  mpc_samples: 16     # stored plans tried, nearest first
  library_search_samples: 32
  library_search_iterations: 5
  library_search_start: both
  init: ../zoo/hopper-trpo/hopper-trpo.policy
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
