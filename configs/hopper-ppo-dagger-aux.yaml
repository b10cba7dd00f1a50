# hopper-ppo with a fallback network distilled from the sampling MPC by DAgger (aux.algo:
# dagger, aux.teacher: mpc; docs/fallbacks.md): the shield drives data collection on M' and
# the states where its detector hands over are labelled with the MPC's action (the MPC settings
# of hopper-ppo-mpc-aux.yaml), 2 rounds of 20,000 steps. The deployed shield then costs a
# forward pass per shielded step. Everything else is hopper-ppo.yaml (copy runs/hopper-ppo to
# runs/hopper-ppo-dagger-aux to reuse its attack, ceiling and detector stages).
name: hopper-ppo-dagger-aux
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
  mpc_samples: 8
  mpc_iterations: 2
  dagger_rounds: 2
  steps: 20000
  hyper:
    hidden: [128, 128]
    activation: relu
    normalize_obs: true
    n_epochs: 30
    action_noise: 0.05
evaluate:
  episodes: 200
  c_sweep: 0
  reattack: false
  defense_states: ceiling   # the same 200 states as hopper-ppo-mpc-aux
