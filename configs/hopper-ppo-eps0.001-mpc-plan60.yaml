# hopper-ppo-eps0.001 (the first PPO victim at its own eps) with the ceiling and the fallback
# that reaches it on hopper-ppo: the 16 x 2 sampling MPC of hopper-ppo-mpc-aux-16x2-plan60.yaml,
# replayed on the ceiling's states with 50 performance episodes. The attack, ceiling and
# detector stages are those of hopper-ppo-eps0.001.yaml.
name: hopper-ppo-eps0.001-mpc-plan60
env: hopper
victim: ../zoo/hopper-ppo/v1.policy
seed: 0
attack:
  eps: 0.001
  safe_start_only: true    # perturbed states must satisfy the spec (docs/pipeline.md)
random:
  samples: 10000
bo:
  stride: 10
  calls: 40
  initial: 10
ceiling:
  max_states: 200          # a seeded sample of the unsafe BO states: the sampling search costs up to
                           # samples x iterations rollouts per state (docs/ceiling.md)
features:
  enabled: true
  fractions: [0.2]         # BO re-attacks on the top 20% of dims by forest MDI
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
