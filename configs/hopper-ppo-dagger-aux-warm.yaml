# hopper-ppo with a fallback network distilled from the warm-started sampling MPC by DAgger
# (docs/fallbacks.md). Beside hopper-ppo-dagger-aux.yaml (session 7: 2 rounds of 20,000 steps,
# the teacher searching cold at every labelled state), the teacher now warm-starts on
# consecutive labelled steps as it does when deployed, M' starts exactly at the BO unsafe states
# half of the time (start_states: perturbed), 4 rounds of 25,000 steps, and the student is a
# 256-256 network fitted for 50 epochs. The teacher is the MPC of hopper-ppo-mpc-aux.yaml
# (8 x 2 plans of 250 steps). Copy runs/hopper-ppo (made by this build) to
# runs/hopper-ppo-dagger-aux-warm to reuse its attack, ceiling and detector stages.
name: hopper-ppo-dagger-aux-warm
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
  mpc_samples: 8
  mpc_iterations: 2
  dagger_rounds: 4
  start_states: perturbed
  steps: 25000
  hyper:
    hidden: [256, 256]
    activation: relu
    normalize_obs: true
    n_epochs: 50
    action_noise: 0.05
evaluate:
  episodes: 200
  c_sweep: 0
  reattack: false
  defense_states: ceiling   # the same 200 states as hopper-ppo-mpc-aux
