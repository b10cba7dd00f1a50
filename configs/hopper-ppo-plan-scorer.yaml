# The plan scorer on hopper-ppo (docs/fallbacks.md "Plan scorer"): at a hand-over the shield's
# fallback scores the victim and the 32 nearest stored plans with a classifier and flies the
# one most likely to hold, without simulating any of them. The plans are a sampling ceiling of
# *other* states than the ones the defense is replayed on: every unsafe state of this run's
# random attack (the replays are the ceiling's 200 BO states), made first with
#   advshield ceiling --env hopper --policy zoo/hopper-ppo/hopper-ppo.policy \
#     --attack runs/hopper-ppo-plan-library/attack_random.h5 --seed 5 \
#     --out runs/hopper-ppo-random-ceiling-all
# The stages before aux are those of hopper-ppo-plan-library (copy its directory with its
# manifest to reuse them).
name: hopper-ppo-plan-scorer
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
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: ceiling
