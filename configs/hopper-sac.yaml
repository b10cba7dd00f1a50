# Hopper-sac row of the paper's Table 1 (docs/results.md): advshield run configs/hopper-sac.yaml
# eps 0.11 from the eps search over the three Hopper victims (docs/results.md):
#   advshield eps-search --env hopper --policies zoo/hopper-ppo/hopper-ppo.policy,\
#     zoo/hopper-sac/hopper-sac.policy,zoo/hopper-td3/hopper-td3.policy --seed 0 --start 0.1 --step 0.01
# (the paper's Hopper eps is 0.001; SAC and TD3 have no unsafe rollout up to eps 0.1).
# Budgets are reduced to fit a 2-core machine (MuJoCo steps cost ~40 us with the policy):
# 10,000 random samples instead of 40,000, BO on every 10th nominal state, 500 evaluation
# episodes and 100 per C value.
name: hopper-sac
env: hopper
victim: ../zoo/hopper-sac/hopper-sac.policy
seed: 0
attack:
  eps: 0.11
  safe_start_only: true    # perturbed states must satisfy the spec (docs/pipeline.md)
random:
  samples: 10000
bo:
  stride: 10
  calls: 40
  initial: 10
ceiling:
  max_states: 200          # a seeded sample of the unsafe BO states: the sampling search costs up to
                           # samples x iterations rollouts per state (docs/ceiling.md)
features:
  enabled: true
  fractions: [0.2]         # BO re-attacks on the top 20% of dims by forest MDI
detector:
  kind: mlp
  data: [bo, random]
aux:
  # The paper's RL auxiliary policy on M': PPO, started from the PPO victim's weights (`init`
  # takes on-policy actors only, so not the SAC victim's) with its hyper-parameters
  # (zoo/hopper-ppo/v1-config.yaml). This row was run with the first PPO victim,
  # zoo/hopper-ppo/v1.policy (94.5% safe), before hopper-ppo was retrained (zoo/README.md).
  algo: ppo
  init: ../zoo/hopper-ppo/v1.policy
  steps: 200000
  hyper:
    hidden: [64, 64]
    activation: tanh
    normalize_obs: true
    normalize_reward: true
    n_steps: 2048
    batch_size: 64
    n_epochs: 10
    learning_rate: 1.0e-4
evaluate:
  episodes: 500
  c_sweep: 10
  c_sweep_episodes: 100
