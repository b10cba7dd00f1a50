# car-platoon-8-ddpg-stride4 with the LQR as the shield's fallback (compare the RL aux of
# car-platoon-8-ddpg-stride4.yaml and the ceiling, docs/results.md). Everything else is that config.
name: car-platoon-8-ddpg-stride4-lqr-aux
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
  policy: lqr            # the env's LQR controller as the fallback instead of an RL-trained one
evaluate:
  episodes: 1000
  c_sweep: 10
  c_sweep_episodes: 1000
