# car-platoon-8-ddpg at the paper's budget (every nominal state) with the LQR as the shield's
# fallback: compare the RL aux of car-platoon-8-ddpg.yaml against the same ceiling
# (docs/results.md). Everything but the aux section is that config, so the two runs share
# their attack, ceiling and detector stages.
name: car-platoon-8-ddpg-lqr-aux
env: car-platoon-8
victim: ../zoo/car-platoon-8-ddpg/car-platoon-8-ddpg.policy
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
  fractions: [0.2, 0.5]     # BO re-attacks on the top dims by forest MDI
detector:
  kind: mlp
  data: [bo, random]
aux:
  policy: lqr              # the env's LQR controller as the fallback instead of an RL-trained one
evaluate:
  episodes: 1000
  c_sweep: 10
  c_sweep_episodes: 1000
