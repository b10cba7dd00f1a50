# car-platoon-4-ddpg with a fallback network distilled from the linear MPC by DAgger
# (aux.algo: dagger, docs/fallbacks.md): the shield drives data collection on M' and the
# states where its detector hands over are labelled with the MPC's action, 3 rounds of 50,000
# steps. The deployed shield then costs a forward pass instead of an LP per shielded step.
# Everything else is car-platoon-4-ddpg.yaml.
name: car-platoon-4-ddpg-dagger-aux
env: car-platoon-4
victim: ../zoo/car-platoon-4-ddpg/car-platoon-4-ddpg.policy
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
features:
  enabled: true
  fractions: [0.3]     # BO re-attacks on the top dims by forest MDI
detector:
  kind: mlp
  data: [bo, random]
aux:
  algo: dagger
  teacher: mpc
  dagger_rounds: 3
  steps: 50000
  hyper:
    hidden: [64, 64]
    activation: relu
    normalize_obs: true
    n_epochs: 30
    action_noise: 0.05
evaluate:
  episodes: 1000
  c_sweep: 10
  c_sweep_episodes: 1000
