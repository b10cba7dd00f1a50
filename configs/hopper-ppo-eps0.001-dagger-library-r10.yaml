# A network fallback distilled from hopper-ppo-eps0.001-plan-library-look1000-from-both's plan
# library (12 of its 12 certified states kept) by DAgger, as configs/hopper-td3-dagger-library-r10.yaml
# does for the TD3 victim: 10 rounds of 30,000 steps from perturbed attack states, the student
# started as the victim and fitted to convergence. Every stage before the fallback is the
# library row's, so it runs on a copy of that run directory:
#   cp -r runs/hopper-ppo-eps0.001-plan-library runs/hopper-ppo-eps0.001-dagger-library-r10
#   advshield run configs/hopper-ppo-eps0.001-dagger-library-r10.yaml --out runs/hopper-ppo-eps0.001-dagger-library-r10
name: hopper-ppo-eps0.001-dagger-library-r10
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
  algo: dagger
  teacher: ../runs/hopper-ppo-eps0.001-random-ceiling/ceiling.h5
  mpc_horizon: 1000              # the teacher: every plan checked to the episode's end
  mpc_samples: 16                # stored plans tried, nearest first
  library_search_samples: 16     # where none holds: a search of 16 plans per iteration
  library_search_iterations: 2
  library_search_start: both
  init: ../zoo/hopper-ppo/v1.policy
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
