# The Ant row at eps 0.15 (docs/results.md "Ant"): configs/ant-trpo.yaml with a radius that
# moves this victim. At the paper's 0.0075 a random attack of 10,000 samples found 3 unsafe
# states and BO 2 of 4,000; a sweep of 1000 random samples per eps (advshield attack --env ant
# --policy zoo/ant-trpo/ant-trpo.policy --method random --eps E --samples 1000
# --safe-start-only --seed 0) found 1 unsafe at 0.02, 0.04 and 0.08 (the victim's own failure
# rate), 31 at 0.15 and 131 at 0.3. Every other setting is the ant-trpo row's.
#   advshield run configs/ant-trpo-eps0.15.yaml --threads 1
name: ant-trpo-eps0.15
env: ant
victim: ../zoo/ant-trpo/ant-trpo.policy
seed: 0
attack:
  eps: 0.15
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
