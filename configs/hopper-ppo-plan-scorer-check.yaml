# configs/hopper-ppo-plan-scorer.yaml, but the candidates are checked in the scorer's order
# with 250-step look-aheads (the first that holds is flown), as the plan library checks them
# nearest first. The stages before aux are those of hopper-ppo-plan-library.
name: hopper-ppo-plan-scorer-check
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
  scorer_flight_points: []   # the tested states only (session 17's first run)
  scorer_lookahead: 250   # check the candidates in the scorer's order, 250 steps each
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: ceiling
