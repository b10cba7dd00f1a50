# f16-ppo with the sampling MPC (aux.policy: mpc, docs/fallbacks.md) as the shield's fallback:
# at every shielded step it restores the aircraft's exact state into its own copy of the
# simulator and searches offsets to the victim's surface commands over 1000 steps (10 s) for a
# plan that keeps the flight limits. The horizon must reach the crash: the victim's first
# violation on these BO states comes 600-700 steps after the attack, and at 300 steps the MPC
# kept the victim's plan until it was too late (docs/results.md). Its cost per shielded step
# is up to samples x iterations plans, so the shield is replayed on the 200 BO states the
# ceiling tested (evaluate.defense_states), with 200 performance episodes and no C sweep or
# re-attack. Everything else is f16-ppo.yaml (copy runs/f16-ppo to runs/f16-ppo-mpc-aux to
# reuse its attack, ceiling and detector stages).
name: f16-ppo-mpc-aux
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
  mpc_horizon: 1000
  mpc_samples: 16
  mpc_iterations: 3
evaluate:
  episodes: 200
  c_sweep: 0
  reattack: false
  defense_states: ceiling
