# car-platoon-4-ddpg row of the paper's Table 1 (docs/results.md): advshield run configs/car-platoon-4-ddpg.yaml
# Budgets are the paper's: 40,000 random samples, BO 10 + 30 calls on every nominal state,
# eps "*" = the half-widths of the benchmark's initial set.
name: car-platoon-4-ddpg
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
  # hyper-parameters of the victim (zoo/car-platoon-4-ddpg/config.yaml): the platoons need small, precise actions
  algo: ddpg
  steps: 100000
  hyper:
    hidden: [64, 64]
    activation: relu
    learning_rate: 1.0e-3
    batch_size: 256
    buffer_size: 200000
    learning_starts: 0
    action_noise: 0.02
    normalize_obs: true
evaluate:
  episodes: 1000
  c_sweep: 10
  c_sweep_episodes: 1000
