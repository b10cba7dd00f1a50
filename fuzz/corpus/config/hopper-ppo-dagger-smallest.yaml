# hopper-ppo-dagger-plan60 with a teacher whose labels are closer to a function of the state:
# the plan60 MPC with a price on its plans' mean squared offset (mpc_offset_weight 0.1), so
# where the victim's own plan fails it searches every iteration and applies the smallest safe
# correction it found instead of the first (docs/fallbacks.md "Smallest correction"). Copy
# runs/hopper-ppo-dagger-plan60 to runs/hopper-ppo-dagger-smallest to reuse its attack,
# ceiling and detector stages.
name: hopper-ppo-dagger-smallest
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
  algo: dagger
  teacher: mpc
  mpc_horizon: 250
  mpc_samples: 16
  mpc_iterations: 2
  mpc_plan_steps: 60
  mpc_offset_weight: 0.1   # the teacher applies the smallest safe correction it finds (docs/fallbacks.md)
  init: ../zoo/hopper-ppo/hopper-ppo.policy
  dagger_rounds: 3
  start_states: perturbed
  steps: 15000
  hyper:
    hidden: [64, 64]
    activation: tanh
    normalize_obs: true
    learning_rate: 1.0e-3
    n_epochs: 300          # the 30 epochs of hopper-ppo-dagger-plan60 left the fit still falling
    action_noise: 0.05
evaluate:
  episodes: 200
  c_sweep: 0
  reattack: false
  defense_states: ceiling   # the same 200 states as hopper-ppo-mpc-aux-16x2-plan60
