# f16-ppo with the sampling MPC as a predictive safety filter (docs/results.md): the detector
# always fires (threshold C = 1), so at every step the MPC checks the victim's own plan over
# 1500 steps (15 s) and keeps the victim's action when that plan stays 0.05 inside the flight
# limits; otherwise it searches offsets over the first 150 steps (mpc_plan_steps) for a plan
# that does. The gated shield (configs/f16-ppo-mpc-aux-plan150.yaml) loses states when the
# detector hands control back to the victim between its interventions; this one does not.
# Replayed on the ceiling's 200 states with 200 performance episodes. Everything else is
# f16-ppo.yaml (copy runs/f16-ppo to runs/f16-ppo-mpc-always to reuse its attack and ceiling).
name: f16-ppo-mpc-always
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
  threshold: 1.0          # C = 1: the detector always fires, so the MPC flies every step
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
