# The plan-library fallback on hopper-ppo (docs/fallbacks.md "Plan library"): at a hand-over the
# shield's fallback checks the victim, then the 16 nearest stored plans, each for 250 steps on a
# copy of the plant, and flies the first that holds. The library is a sampling ceiling of *other*
# states than the ones the defense is replayed on: 1000 unsafe states of this run's random attack
# (the replays are the ceiling's 200 BO states), made first with
#   advshield ceiling --env hopper --policy zoo/hopper-ppo/hopper-ppo.policy \
#     --attack runs/hopper-ppo-plan-library/attack_random.h5 --max-states 1000 --seed 5 \
#     --out runs/hopper-ppo-plan-library-lib
# The stages before aux are those of hopper-ppo-dagger-smallest-r6 (copy its directory with its
# manifest to reuse them).
name: hopper-ppo-plan-library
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
  policy: ../runs/hopper-ppo-plan-library-lib/ceiling.h5
  mpc_horizon: 250    # look-ahead of each checked plan
  mpc_samples: 16     # stored plans tried, nearest first
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: ceiling
