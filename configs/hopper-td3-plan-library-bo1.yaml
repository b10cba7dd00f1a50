# configs/hopper-td3-plan-library.yaml with a denser library, as on F16: the certified plans
# of a ceiling of every unsafe state of a second BO attack of the TD3 victim (seed 1, so
# another nominal trajectory; none of its states is replayed), made with
#   advshield attack --env hopper --policy zoo/hopper-td3/hopper-td3.policy --method bo \
#     --eps 0.11 --stride 10 --calls 40 --initial 10 --safe-start-only --seed 1 \
#     --out runs/hopper-td3-bo-seed1
#   advshield ceiling --env hopper --policy zoo/hopper-td3/hopper-td3.policy \
#     --attack runs/hopper-td3-bo-seed1/attack_bo.h5 --seed 5 --out runs/hopper-td3-bo-seed1-ceiling
# The stages before aux are those of hopper-td3-plan-library (copy its directory with its
# manifest to reuse them).
name: hopper-td3-plan-library-bo1
env: hopper
victim: ../zoo/hopper-td3/hopper-td3.policy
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
  policy: ../runs/hopper-td3-bo-seed1-ceiling/ceiling.h5
  mpc_horizon: 250    # look-ahead of each checked plan
  mpc_samples: 16     # stored plans tried, nearest first
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: ceiling
