# The plan-library fallback on f16-ppo (docs/fallbacks.md "Plan library"): at a hand-over the
# shield's fallback checks the victim, then the 16 nearest stored plans, each over 1500 steps
# on a copy of the plant, and flies the first that holds. The library is a sampling ceiling of
# *other* states than the ones the defense is replayed on: the unsafe states of a second BO
# attack (seed 1) of the same victim, made after `--stop-after ceiling` with
#   advshield attack --env f16-gcas --policy zoo/f16-gcas-ppo/f16-gcas-ppo.policy --method bo \
#     --eps-from-initial-set --safe-start-only --calls 40 --initial 10 --seed 1 --out runs/f16-ppo-bo-seed1
#   advshield ceiling --env f16-gcas --policy zoo/f16-gcas-ppo/f16-gcas-ppo.policy \
#     --attack runs/f16-ppo-bo-seed1/attack_bo.h5 --max-states 1000 --seed 5 \
#     --out runs/f16-ppo-plan-library-lib
# (the replays are this run's ceiling of 200 BO states, seed 0). The plans are the ceiling's
# own: 4 offsets over the first 60 steps, the victim flying the rest.
name: f16-ppo-plan-library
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
  policy: ../runs/f16-ppo-plan-library-lib/ceiling.h5
  mpc_horizon: 1500   # look-ahead of each checked plan
  mpc_samples: 16     # stored plans tried, nearest first
evaluate:
  episodes: 200
  c_sweep: 0
  reattack: false
  defense_states: ceiling
