# hopper-ppo-mpc-aux with twice the plans per iteration (16 x 2 of 250 steps, warm-started):
# 109 of the 117 certified states against 107 at 8 x 2 (docs/results.md). Copy runs/hopper-ppo
# to runs/hopper-ppo-mpc-aux-16x2 to reuse its attack, ceiling and detector stages; the
# shield is replayed on the ceiling's 200 states with 50 performance episodes.
name: hopper-ppo-mpc-aux-16x2
env: hopper
victim: ../zoo/hopper-ppo/hopper-ppo.policy
seed: 0
attack:
  eps: 0.11
  safe_start_only: true    # perturbed states must satisfy the spec (docs/pipeline.md)
random:
  samples: 10000
bo:
  stride: 10
  calls: 40
  initial: 10
ceiling:
  max_states: 200
features:
  enabled: true
  fractions: [0.2]
detector:
  kind: mlp
  data: [bo, random]
aux:
  policy: mpc
  mpc_horizon: 250
  mpc_samples: 16
  mpc_iterations: 2
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: ceiling
