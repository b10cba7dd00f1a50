# The A2C Hopper victim with the sampling MPC of hopper-sac-mpc-plan60.yaml (16 x 2 plans of
# 250 steps, offsets over the first 60, the victim flying the rest), replayed on the states the
# ceiling certified, with 50 performance episodes. The attack, ceiling and detector stages are
# those of hopper-a2c-plan-library-search32x5-from-victim.yaml, so it runs on a copy of that run directory:
#   cp -r runs/hopper-a2c-plan-library-search32x5-from-victim runs/hopper-a2c-mpc-plan60
#   advshield run configs/hopper-a2c-mpc-plan60.yaml --out runs/hopper-a2c-mpc-plan60
name: hopper-a2c-mpc-plan60
env: hopper
victim: ../zoo/hopper-a2c/hopper-a2c.policy
seed: 0
attack:
  eps: 0.11
  safe_start_only: true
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
  defense_states: recoverable   # the MPC costs up to 8,000 simulated steps per shielded step: replay
                                 # only the certified states
