# configs/f16-ppo-plan-library-always.yaml replayed on every unsafe BO state (6450), not only
# the 200 the ceiling tested; the defense of the recoverable is still read on those 200. The
# stages before the detector are those of f16-ppo-plan-library.
name: f16-ppo-plan-library-always-all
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
  threshold: 1        # C = 1: the detector always fires, the library is a safety filter
aux:
  policy: ../runs/f16-ppo-plan-library-lib/ceiling.h5
  mpc_horizon: 1500   # look-ahead of each checked plan
  mpc_samples: 16     # stored plans tried, nearest first
evaluate:
  episodes: 200
  c_sweep: 0
  reattack: false
  defense_states: all   # every unsafe BO state, not only the ceiling's 200
