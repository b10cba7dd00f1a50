# The plan60 sampling MPC (configs/hopper-ppo-mpc-aux-16x2-plan60.yaml) on the states of
# hopper-ppo-plan-library (this build's attack and ceiling), to compare the two fallbacks on
# the same 200 states. The stages before aux are those of hopper-ppo-dagger-smallest-r6.
name: hopper-ppo-plan-library-mpc
env: hopper
victim: ../zoo/hopper-ppo/hopper-ppo.policy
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
  mpc_plan_steps: 60
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: ceiling
