# hopper-sac with the ceiling and the fallback that reaches it on hopper-ppo: the 16 x 2 sampling
# MPC of hopper-ppo-mpc-aux-16x2-plan60.yaml (offsets over the first 60 of 250 steps, the victim
# flying the rest), replayed on the ceiling's 200 states with 50 performance episodes. The
# attack, ceiling and detector stages are those of hopper-sac.yaml.
name: hopper-sac-mpc-plan60
env: hopper
victim: ../zoo/hopper-sac/hopper-sac.policy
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
