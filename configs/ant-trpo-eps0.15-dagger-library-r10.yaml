# ant-trpo-eps0.15-dagger-library.yaml with 10 rounds of 30,000 steps, as
# hopper-td3-dagger-library-r10.yaml: the 3 rounds of 15,000 steps labelled only 1193 states.
# A network fallback distilled from ant-trpo-eps0.15-plan-library's plan library by DAgger, as
# configs/hopper-td3-dagger-library.yaml does for the Hopper TD3 victim: the teacher labels the
# states where the shield hands over, 3 rounds of 15,000 steps from perturbed attack states,
# the student started as the victim and fitted to convergence. Every stage before the fallback
# is the library row's, so it runs on a copy of that run directory:
#   cp -r runs/ant-trpo-eps0.15-plan-library runs/ant-trpo-eps0.15-dagger-library-r10
#   advshield run configs/ant-trpo-eps0.15-dagger-library-r10.yaml --out runs/ant-trpo-eps0.15-dagger-library-r10
name: ant-trpo-eps0.15-dagger-library-r10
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
  algo: dagger
  teacher: ../runs/ant-trpo-eps0.15-random-ceiling/ceiling.h5
  mpc_horizon: 250               # the teacher: look-ahead of each checked plan
  mpc_samples: 16                # stored plans tried, nearest first
  library_search_samples: 16     # where none holds: a search of 16 plans per iteration
  library_search_iterations: 2
  init: ../zoo/ant-trpo/ant-trpo.policy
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
