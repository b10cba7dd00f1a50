# hopper-trpo-plan-library-search32x5-from-victim.yaml with the library settings of the best
# hopper-td3 and hopper-ppo-eps0.001 rows (session 21): every stored plan and the search where
# none holds is checked up to the episode's end (a 1000-step look-ahead, which stops at the
# horizon), and the search starts from the best candidate, then from the victim alone. The shield
# is replayed on the states the ceiling certified. Every other stage is that row's, so it runs on
# a copy of its run directory:
#   cp -r runs/hopper-trpo-plan-library-search32x5-from-victim runs/hopper-trpo-plan-library-search32x5-look1000-from-both
#   advshield run configs/hopper-trpo-plan-library-search32x5-look1000-from-both.yaml --out runs/hopper-trpo-plan-library-search32x5-look1000-from-both
name: hopper-trpo-plan-library-search32x5-look1000-from-both
env: hopper
victim: ../zoo/hopper-trpo/hopper-trpo.policy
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
  policy: ../runs/hopper-trpo-random-ceiling-all/ceiling.h5
  mpc_horizon: 1000     # look-ahead of each checked plan: to the episode's end
  mpc_samples: 16
  library_search_samples: 32
  library_search_iterations: 5
  library_search_start: both    # from the best candidate, then from the victim alone
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: recoverable   # the defense of the recoverable needs only the certified states
