# hopper-ppo with a fallback network distilled by DAgger from the MPC that reaches the ceiling
# (hopper-ppo-mpc-aux-16x2-plan60.yaml: 16 x 2 plans of 250 steps, offsets over the first 60,
# 113/117 certified states kept). The student starts as the victim's own network (aux.init:
# 64-64 tanh with the victim's observation statistics), so on the states where the teacher
# keeps the victim's action it is right from the start and the fit only learns the teacher's
# corrections. M' starts exactly at the BO unsafe states half of the time; 3 rounds of 15,000
# steps; the shield's hand-over states are labelled. Copy runs/hopper-ppo (made by this build)
# to runs/hopper-ppo-dagger-plan60 to reuse its attack, ceiling and detector stages.
name: hopper-ppo-dagger-plan60
env: hopper
victim: ../zoo/hopper-ppo/hopper-ppo.policy
seed: 0
attack:
  eps: 0.11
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
  fractions: [0.2]
detector:
  kind: mlp
  data: [bo, random]
aux:
  algo: dagger
  teacher: mpc
  mpc_horizon: 250
  mpc_samples: 16
  mpc_iterations: 2
  mpc_plan_steps: 60
  init: ../zoo/hopper-ppo/hopper-ppo.policy
  dagger_rounds: 3
  start_states: perturbed
  steps: 15000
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
  defense_states: ceiling   # the same 200 states as hopper-ppo-mpc-aux-16x2-plan60
