# configs/hopper-ppo-plan-scorer.yaml, with the scorer also trained on the states each
# certificate reaches 30, 60 and 120 steps after its start: where the fallback re-chooses after
# a plan, or after the shield handed back, and where the victim alone often holds. The stages
# before aux are those of hopper-ppo-plan-library.
name: hopper-ppo-plan-scorer-flight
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
  algo: plan-scorer
  teacher: ../runs/hopper-ppo-random-ceiling-all/ceiling.h5
  mpc_samples: 32     # candidates: the victim and the 32 nearest stored plans
  scorer: mlp
  scorer_flight_points: [0.5, 1, 2]   # and the states 30, 60 and 120 steps along each certificate
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: ceiling
