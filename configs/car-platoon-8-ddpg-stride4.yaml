# car-platoon-8-ddpg with a quarter of the paper's BO budget (every 4th nominal state), the budget the
# results in docs/results.md could afford on 2 cores; configs/car-platoon-8-ddpg.yaml has the full one.
name: car-platoon-8-ddpg-stride4
env: car-platoon-8
victim: ../zoo/car-platoon-8-ddpg/car-platoon-8-ddpg.policy
seed: 0
attack:
  eps: "*"
  safe_start_only: true    # perturbed states must satisfy the spec (docs/pipeline.md)
random:
  samples: 40000
bo:
  stride: 4              # every 4th nominal state: 500 of 2000 (a quarter of the paper budget)
  calls: 40
  initial: 10
features:
  enabled: true
  fractions: [0.2]       # BO re-attack on the top 20% dims by forest MDI
detector:
  kind: mlp
  data: [bo, random]
aux:
  # hyper-parameters of the victim (zoo/car-platoon-8-ddpg/config.yaml): the platoons need small, precise actions
  algo: ddpg
  steps: 100000
  hyper:
    hidden: [64, 64]
    activation: relu
    learning_rate: 1.0e-4
    batch_size: 256
    buffer_size: 300000
    learning_starts: 10000
    action_noise: 0.1
evaluate:
  episodes: 1000
  c_sweep: 10
  c_sweep_episodes: 1000
