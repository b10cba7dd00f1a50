# car-platoon-4-ddpg with a fallback network distilled from the linear MPC by DAgger
# (aux.algo: dagger, docs/fallbacks.md): the shield drives data collection on M' and the
# states where its detector hands over are labelled with the MPC's action, rounds of 50,000
# steps. The deployed shield then costs a forward pass instead of an LP per shielded step.
# Session 7: M' starts exactly at the BO attack's unsafe states (start_states: perturbed),
# 4 rounds, a 256-256 network and 50 epochs (the first version, 3 rounds from the rollout
# states with 64-64 and 30 epochs, kept 76.8% of the recoverable states; docs/results.md).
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
  dagger_rounds: 4
  start_states: perturbed
  steps: 50000
  hyper:
    hidden: [256, 256]
    activation: relu
    normalize_obs: true
    n_epochs: 50
    action_noise: 0.05
evaluate:
  episodes: 1000
  c_sweep: 10
  c_sweep_episodes: 1000
