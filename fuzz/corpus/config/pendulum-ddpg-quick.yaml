# Reduced budgets of pendulum-ddpg.yaml for tests and smoke runs (about 20 s on 2 cores).
name: pendulum-ddpg-quick
env: pendulum
victim: ../zoo/pendulum-ddpg/pendulum-ddpg.policy
seed: 0
attack:
  eps: "*"
  safe_start_only: true    # perturbed states must satisfy the spec (docs/pipeline.md)
random:
  samples: 2000
bo:
  stride: 20
  calls: 20
  initial: 8
  candidates: 1000
detector:
  kind: mlp
  data: [bo, random]
  max_safe: 4000
  max_unsafe: 4000
  learning_rates: [1.0e-3]
  batch_sizes: [256]
  min_epochs: 2
  max_epochs: 8
  hidden: [64, 64]
aux:
  algo: ddpg
  steps: 3000
  hyper:
    hidden: [64, 64]
    activation: relu
    learning_rate: 1.0e-3
    batch_size: 64
    buffer_size: 10000
    learning_starts: 500
    log_interval: 500
    checkpoint_interval: 1000
evaluate:
  episodes: 200
  c_sweep: 4
  c_sweep_episodes: 100
