# Reduced budgets of pendulum-weak-lqr.yaml for tests and smoke runs.
name: pendulum-weak-lqr-quick
env: pendulum
victim: "0.35*lqr"     # a deliberately weak controller: 0.35 x the LQR gain
seed: 1                # the nominal trajectories of seeds 0 (quick budget) and 2-4 (full budget) had no BO adversarial state at this eps
attack:
  eps: 0.08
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
