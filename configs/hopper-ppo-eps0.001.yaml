# Hopper-ppo row at the PPO-only eps (docs/results.md): advshield run configs/hopper-ppo-eps0.001.yaml
# eps 0.001 from the eps search (advshield eps-search --env hopper --policies
# zoo/hopper-ppo/v1.policy --seed 0; docs/results.md), the paper's Hopper value too.
# Run with the first PPO victim, zoo/hopper-ppo/v1.policy (94.5% safe), before hopper-ppo was
# retrained (zoo/README.md).
# Budgets are reduced to fit a 2-core machine (MuJoCo steps cost ~40 us with the policy):
# 10,000 random samples instead of 40,000, BO on every 10th nominal state, 500 evaluation
# episodes and 100 per C value.
name: hopper-ppo-eps0.001
env: hopper
victim: ../zoo/hopper-ppo/v1.policy
seed: 0
attack:
  eps: 0.001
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
  # The paper's RL auxiliary policy on M', PPO started from the victim's weights (`init`) with
  # the victim's hyper-parameters (zoo/hopper-ppo/v1-config.yaml).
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
