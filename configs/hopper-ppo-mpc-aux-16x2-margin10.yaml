# hopper-ppo-mpc-aux-16x2 with plans that must keep 0.1 (not 0.05) inside the spec before the
# search stops (docs/results.md). Copy runs/hopper-ppo-mpc-aux-16x2 to
# runs/hopper-ppo-mpc-aux-16x2-margin10 to reuse its attack, ceiling and detector stages; the
# shield is replayed on the ceiling's 200 states with 50 performance episodes.
name: hopper-ppo-mpc-aux-16x2-margin10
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
  mpc_margin: 0.1        # plans must keep 0.1 inside the spec (default 0.05)
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: ceiling
