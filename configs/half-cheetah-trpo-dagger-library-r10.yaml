# half-cheetah-trpo-dagger-library.yaml with 10 rounds of 30,000 steps (6.7x its env steps): the
# 3-round student loses the 25 states of nominal step 440, which it meets in few episodes.
# A network distilled by DAgger from the plan library of half-cheetah-trpo-plan-library.yaml
# (docs/fallbacks.md "Distilled fallback (DAgger)"): the shield hands over to the library in
# round 0 and to the current student after it, every state where the detector fires is labelled
# with the library's action, and the student (started as the victim) is refit on all labels. The
# deployed fallback is then one MLP forward pass per shielded step. On a copy of the library
# row's directory (same attacks, ceiling, detector and library):
#   cp -r runs/half-cheetah-trpo-plan-library runs/half-cheetah-trpo-dagger-library-r10
#   advshield run configs/half-cheetah-trpo-dagger-library-r10.yaml
name: half-cheetah-trpo-dagger-library-r10
env: half-cheetah
victim: ../zoo/half-cheetah-trpo/half-cheetah-trpo.policy
seed: 0
attack:
  eps: 0.02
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
  teacher: ../runs/half-cheetah-trpo-random-ceiling/ceiling.h5
  mpc_horizon: 250               # the teacher: look-ahead of each checked plan
  mpc_samples: 16                # stored plans tried, nearest first
  library_search_samples: 16     # where none holds: a search of 16 plans per iteration
  library_search_iterations: 2
  init: ../zoo/half-cheetah-trpo/half-cheetah-trpo.policy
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
  defense_states: ceiling
