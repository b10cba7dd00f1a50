# The plan scorer on f16-ppo (docs/fallbacks.md "Plan scorer"): at a hand-over a classifier
# scores the victim and the 32 nearest stored plans of the library of
# configs/f16-ppo-plan-library.yaml (made as described there) and the fallback flies the one
# most likely to hold, without simulating any. The stages before aux are those of
# f16-ppo-plan-library (copy its directory with its manifest to reuse them).
name: f16-ppo-plan-scorer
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
  algo: plan-scorer
  teacher: ../runs/f16-ppo-plan-library-lib/ceiling.h5
  scorer: mlp
  mpc_samples: 32     # candidates: the victim and the 32 nearest stored plans
evaluate:
  episodes: 200
  c_sweep: 0
  reattack: false
  defense_states: ceiling
