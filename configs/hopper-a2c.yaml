# Hopper-a2c row of the paper's Table 1 (docs/results.md), the paper's own Hopper algorithm:
#   advshield run configs/hopper-a2c.yaml
# Attack, ceiling, features and detector as hopper-td3.yaml (eps 0.11, the Hopper rows' eps;
# docs/results.md "eps"), with the same reduced budgets: 10,000 random samples, BO on every
# 10th nominal state, a ceiling of 200 sampled BO states, 500 evaluation episodes and 100 per
# C value. hopper-a2c-plan-library-search32x5-from-victim.yaml runs the plan library on a copy.
name: hopper-a2c
env: hopper
victim: ../zoo/hopper-a2c/hopper-a2c.policy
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
  # The paper's RL auxiliary policy on M': A2C, started from the victim's weights with its
  # hyper-parameters (zoo/hopper-a2c/config.yaml).
  algo: a2c
  init: ../zoo/hopper-a2c/hopper-a2c.policy
  steps: 200000
  hyper:
    hidden: [64, 64]
    activation: tanh
    normalize_obs: true
    normalize_reward: true
evaluate:
  episodes: 500
  c_sweep: 10
  c_sweep_episodes: 100
