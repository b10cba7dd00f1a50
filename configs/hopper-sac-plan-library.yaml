# The plan-library fallback of hopper-ppo-plan-library-all.yaml around the SAC victim
# (docs/fallbacks.md "Plan library"): at a hand-over the shield's fallback checks the victim,
# then the 16 nearest stored plans, each for 250 steps on a copy of the plant, and flies the
# first that holds. The library is a sampling ceiling of *other* states than the ones the
# defense is replayed on: every unsafe state of this run's random attack (the replays are the
# ceiling's 200 BO states). Made in three steps:
#   advshield run configs/hopper-sac-plan-library.yaml --stop-after detector
#   advshield ceiling --env hopper --policy zoo/hopper-sac/hopper-sac.policy \
#     --attack runs/hopper-sac-plan-library/attack_random.h5 --seed 5 \
#     --out runs/hopper-sac-random-ceiling-all
#   advshield run configs/hopper-sac-plan-library.yaml
# The other stages have the settings of hopper-sac-mpc-plan60.yaml, so the two rows replay the
# shield on the same kind of states.
name: hopper-sac-plan-library
env: hopper
victim: ../zoo/hopper-sac/hopper-sac.policy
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
  policy: ../runs/hopper-sac-random-ceiling-all/ceiling.h5
  mpc_horizon: 250    # look-ahead of each checked plan
  mpc_samples: 16     # stored plans tried, nearest first
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: ceiling
