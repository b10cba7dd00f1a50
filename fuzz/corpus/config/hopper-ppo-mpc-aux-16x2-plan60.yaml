# hopper-ppo-mpc-aux-16x2 with the plan shape of the ceiling's certificates: offsets over the
# first 60 steps of the 250-step horizon (4 knots of 15 steps), the victim flying the rest
# (docs/results.md: the states the 16 x 2 MPC loses are lost from the first shielded step, and
# the certificates that prove them recoverable are 60-step corrections). Copy
# runs/hopper-ppo-mpc-aux-16x2 to runs/hopper-ppo-mpc-aux-16x2-plan60 to reuse its attack,
# ceiling and detector stages; the shield is replayed on the ceiling's 200 states with 50
# performance episodes.
name: hopper-ppo-mpc-aux-16x2-plan60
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
  mpc_plan_steps: 60     # offsets over the first 60 steps (4 knots of 15), the victim flying the rest
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: ceiling
