# Ant-trpo row of the paper's Table 1 (docs/results.md): advshield run configs/ant-trpo.yaml
# eps 0.0075 is the paper's Ant eps. The paper's procedure on our Ant victim (advshield eps-search
# --env ant --policies zoo/ant-trpo/ant-trpo.policy --seed 0) stops at its first grid point,
# 0.001, because the victim already falls from 2 of 1000 unperturbed initial states (99.8%
# safe): it does not measure what a perturbation does there (docs/results.md "Ant").
# Budgets as the Hopper and HalfCheetah rows (a 2-core machine): 10,000 random samples, BO on
# every 10th nominal state, the ceiling of up to 200 unsafe BO states, 500 evaluation episodes
# and 100 per C value.
name: ant-trpo
env: ant
victim: ../zoo/ant-trpo/ant-trpo.policy
seed: 0
attack:
  eps: 0.0075
  safe_start_only: true    # perturbed states must satisfy the spec (docs/pipeline.md)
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
  fractions: [0.2]         # BO re-attacks on the top 20% of dims by forest MDI
detector:
  kind: mlp
  data: [bo, random]
aux:
  # The paper's RL auxiliary policy on M': TRPO, started from the victim's weights with its
  # hyper-parameters (zoo/ant-trpo/config.yaml).
  algo: trpo
  init: ../zoo/ant-trpo/ant-trpo.policy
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
