# car-platoon-4-ddpg with the LQR controller as the shield's fallback policy instead of an
# auxiliary policy trained by RL (docs/results.md: the RL auxiliary policy of car-platoon-4-ddpg.yaml
# does not learn to keep the platoon safe in 100k steps). Everything else is car-platoon-4-ddpg.yaml.
name: car-platoon-4-ddpg-290k-lqr-aux
env: car-platoon-4
victim: ../zoo/car-platoon-4-ddpg/car-platoon-4-ddpg-290k.policy   # the 290k checkpoint: margin 0.056 (zoo/README.md)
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
  policy: lqr            # the env's LQR controller as the fallback instead of an RL-trained one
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
