# Hopper-trpo row of the paper's Table 1 (docs/results.md), the paper's own Hopper algorithm:
#   advshield run configs/hopper-trpo.yaml
# Attack, ceiling, features and detector as hopper-td3.yaml (eps 0.11, the Hopper rows' eps;
# docs/results.md "eps"), with the same reduced budgets: 10,000 random samples, BO on every
# 10th nominal state, a ceiling of 200 sampled BO states, 500 evaluation episodes and 100 per
# C value. hopper-trpo-plan-library-search32x5-from-victim.yaml runs the plan library on a copy.
name: hopper-trpo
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
  # The paper's RL auxiliary policy on M': TRPO, started from the victim's weights with its
  # hyper-parameters (zoo/hopper-trpo/config.yaml).
  algo: trpo
  init: ../zoo/hopper-trpo/hopper-trpo.policy
  steps: 200000
  hyper:
    hidden: [64, 64]
    activation: tanh
    normalize_obs: true
    normalize_reward: true
    n_steps: 2048
    batch_size: 128
    gamma: 0.99
    gae_lambda: 0.95
    learning_rate: 1.0e-3
    n_critic_updates: 20
    cg_max_steps: 25
    cg_damping: 0.1
    target_kl: 0.01
evaluate:
  episodes: 500
  c_sweep: 10
  c_sweep_episodes: 100
