# The gated plan150 sampling MPC (configs/f16-ppo-mpc-aux-plan150.yaml) on the states of
# configs/f16-ppo-plan-library.yaml, for a paired comparison with the plan library. The stages
# before aux are that run's (copy its directory with its manifest to reuse them).
name: f16-ppo-plan-library-mpc
env: f16-gcas
victim: ../zoo/f16-gcas-ppo/f16-gcas-ppo.policy
seed: 0
attack:
  eps: "*"
  safe_start_only: true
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
