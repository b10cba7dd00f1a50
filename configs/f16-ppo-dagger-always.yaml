# f16-ppo with a network distilled by DAgger from the predictive safety filter of
# f16-ppo-mpc-always.yaml (the sampling MPC checking the victim's 15-s plan at every step,
# 152/152 certified states kept). With C = 1 every visited state is labelled and the student
# replaces the victim; it starts as the victim's network (aux.init), so where the filter keeps
# the victim's action it is right from the start. M' starts exactly at the BO unsafe states
# half of the time; 3 rounds of 20,000 steps. Everything else is f16-ppo.yaml.
name: f16-ppo-dagger-always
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
  threshold: 1.0          # C = 1: the detector always fires, so the student flies every step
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
    learning_rate: 3.0e-4
    n_epochs: 30
    action_noise: 0.05
evaluate:
  episodes: 200
  c_sweep: 0
  reattack: false
  defense_states: ceiling
