# f16-ppo with a network distilled by DAgger from the gated shield's MPC fallback
# (f16-ppo-mpc-aux-plan150.yaml: 1500-step plans, offsets over the first 150, 110/152 certified
# states kept): only the states where the detector hands over are labelled, and the student
# flies only there. It starts as the victim's network (aux.init). M' starts exactly at the BO
# unsafe states half of the time; 3 rounds of 20,000 steps. Everything else is f16-ppo.yaml
# (copy runs/f16-ppo-dagger-always to reuse its attack, ceiling and detector stages).
name: f16-ppo-dagger-aux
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
    learning_rate: 3.0e-4
    n_epochs: 30
    action_noise: 0.05
evaluate:
  episodes: 200
  c_sweep: 0
  reattack: false
  defense_states: ceiling
