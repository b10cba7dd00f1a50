# hopper-td3-dagger-library-r10.yaml with a teacher that chooses afresh at every labelled state
# (aux.library_search_replan: every-step), so that a label depends on the state alone, not on
# where the flown plan began. Otherwise the r10 row: 10 rounds of 30,000 steps, but the teacher
# has no search where no stored plan holds: with the 32 x 5 search a choice at every label made
# round 0 alone take over 17 minutes on one core (-replan.yaml, stopped), and without it a choice
# costs at most 17 look-aheads of 250 steps. At a hand-over this teacher keeps 25 of 31
# (hopper-td3-plan-library).
# A network fallback distilled by DAgger (docs/fallbacks.md "DAgger"): the teacher is the plan
# library of the TD3 victim's random-attack ceiling (the victim, then the 16 nearest stored
# plans over 250 steps), labelling the states where the shield hands over, 10 rounds of 30,000
# steps from perturbed attack states. The student starts as the
# victim and is fitted to convergence, as hopper-ppo-dagger-smallest. Every stage before the
# fallback is the plan-library row's, so it runs on a copy of that run directory:
#   cp -r runs/hopper-td3-plan-library runs/hopper-td3-dagger-library-r10-replan-nosearch
#   advshield run configs/hopper-td3-dagger-library-r10-replan-nosearch.yaml --out runs/hopper-td3-dagger-library-r10-replan-nosearch
name: hopper-td3-dagger-library-r10-replan-nosearch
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
  algo: dagger
  teacher: ../runs/hopper-td3-random-ceiling-all/ceiling.h5
  mpc_horizon: 250    # the teacher: look-ahead of each checked plan
  mpc_samples: 16     # stored plans tried, nearest first
  library_search_replan: every-step   # the teacher chooses afresh at each label
  init: ../zoo/hopper-td3/hopper-td3.policy
  dagger_rounds: 10
  start_states: perturbed
  steps: 30000
  hyper:
    hidden: [64, 64]
    activation: relu
    normalize_obs: false
    learning_rate: 1.0e-3
    n_epochs: 300
    action_noise: 0.05
evaluate:
  episodes: 50
  c_sweep: 0
  reattack: false
  defense_states: ceiling
