# pendulum-ddpg with the literal definition of docs/pipeline.md (every unsafe rollout counts, also one
# whose perturbed start state already violates the spec). docs/results.md compares it with
# configs/pendulum-ddpg.yaml, which only counts perturbed states that satisfy the spec.
name: pendulum-ddpg-literal
env: pendulum
victim: ../zoo/pendulum-ddpg/pendulum-ddpg.policy
seed: 0
attack:
  eps: "*"
  safe_start_only: false   # the literal definition of docs/pipeline.md: a perturbed state that violates phi counts
random:
  samples: 40000
bo:
  stride: 1
  calls: 40
  initial: 10
detector:
  kind: mlp
  data: [bo, random]
aux:
  algo: ddpg
  steps: 30000
  hyper:
    hidden: [64, 64]
    activation: relu
    learning_rate: 1.0e-3
    batch_size: 128
    buffer_size: 200000
    learning_starts: 1000
    action_noise: 0.1
evaluate:
  episodes: 1000
  c_sweep: 10
  c_sweep_episodes: 1000
