# f16-ppo with the sampling MPC as the shield's fallback (docs/fallbacks.md), looking 1500
# steps (15 s) ahead, past the crash that the BO states cause 6-7 s after the attack, while it
# searches offsets over the first 150 steps only (mpc_plan_steps; the victim flies the rest of
# each plan). Replayed on the ceiling's 200 states with 200 performance episodes. Everything
# else is f16-ppo.yaml (copy runs/f16-ppo to runs/f16-ppo-mpc-aux-plan150 to reuse its
# attack, ceiling and detector stages).
name: f16-ppo-mpc-aux-plan150
env: f16-gcas
victim: ../zoo/f16-gcas-ppo/f16-gcas-ppo.policy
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
ceiling:
  max_states: 200
features:
  enabled: true
  fractions: [0.3]
detector:
  kind: mlp
  data: [bo, random]
aux:
  policy: mpc
  mpc_horizon: 1500
  mpc_plan_steps: 150
  mpc_samples: 16
  mpc_iterations: 3
evaluate:
  episodes: 200
  c_sweep: 0
  reattack: false
  defense_states: ceiling
