# f16-ppo-dagger-aux with a fit that runs to convergence: 300 epochs at a learning rate of
# 1e-3 (at 30 epochs of 3e-4 the validation error of every round was still falling at the last
# epoch). Copy runs/f16-ppo-dagger-aux to reuse its attack, ceiling and detector stages.
name: f16-ppo-dagger-aux-e300
env: f16-gcas
victim: ../zoo/f16-gcas-ppo/f16-gcas-ppo.policy
seed: 0
attack:
  eps: "*"
  safe_start_only: true    # perturbed states must satisfy the spec (docs/pipeline.md)
random:
  samples: 40000
bo:
  stride: 1
  calls: 40
  initial: 10
ceiling:
  max_states: 200
features:
  enabled: true
  fractions: [0.3]
detector:
  kind: mlp
  data: [bo, random]
aux:
  algo: dagger
  teacher: mpc
  mpc_horizon: 1500
  mpc_plan_steps: 150
  mpc_samples: 16
  mpc_iterations: 3
  init: ../zoo/f16-gcas-ppo/f16-gcas-ppo.policy
  dagger_rounds: 3
  start_states: perturbed
  steps: 20000
  hyper:
    hidden: [64, 64]
    activation: tanh
    normalize_obs: true
    learning_rate: 1.0e-3
    n_epochs: 300          # f16-ppo-dagger-aux's 30 epochs left the fit still falling
    action_noise: 0.05
evaluate:
  episodes: 200
  c_sweep: 0
  reattack: false
  defense_states: ceiling
