# hopper-ppo with the sampling MPC (aux.policy: mpc, docs/fallbacks.md) as the shield's fallback:
# at every shielded step it restores the plant's state into its own MuJoCo copy and searches
# offsets to the victim's actions over 250 steps (2 s) for a plan that keeps the spec. Its
# cost per shielded step is up to samples x iterations (8 x 2) plans of 250 simulator steps,
# so the shield is replayed on the 200 BO states the ceiling tested (evaluate.defense_states),
# with 50 performance episodes and no C sweep or re-attack. Everything else is hopper-ppo.yaml.
name: hopper-ppo-mpc-aux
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
  policy: mpc
  mpc_horizon: 250
  mpc_samples: 8
  mpc_iterations: 2
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: ceiling
