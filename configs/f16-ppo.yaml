# F16-ppo row of the paper's Table 1 (docs/results.md): advshield run configs/f16-ppo.yaml
# Budgets are the paper's: 40,000 random samples, BO 10 + 30 calls on every nominal state
# (2,000 of them), eps "*" = the half-widths of the paper's Table A.2 initial set (vt, alpha,
# phi, theta, psi, h, pow: the env's default attack filter).
name: f16-ppo
env: f16-gcas
victim: ../zoo/f16-gcas-ppo/f16-gcas-ppo.policy
seed: 0
attack:
  eps: "*"
  safe_start_only: true    # perturbed states must satisfy the spec (docs/pipeline.md)
random:
  samples: 40000
bo:
  stride: 1
  calls: 40
  initial: 10
ceiling:
  max_states: 200          # a seeded sample of the unsafe BO states: the sampling search costs up to
                           # samples x iterations rollouts per state (docs/ceiling.md)
features:
  enabled: true
  fractions: [0.3]         # BO re-attacks on the top 30% of dims by forest MDI
detector:
  kind: mlp
  data: [bo, random]
aux:
  # The paper's RL auxiliary policy, trained on M' by PPO. PPO from random weights does not learn
  # to fly this loop (zoo/README.md), so the aux starts from the victim's weights (`init`) and its
  # hyper-parameters are the victim's (zoo/f16-gcas-ppo/config.yaml). configs/f16-ppo-lqr-aux.yaml
  # uses the autopilot's LQR as the fallback instead.
  algo: ppo
  init: ../zoo/f16-gcas-ppo/f16-gcas-ppo.policy
  steps: 300000
  hyper:
    hidden: [64, 64]
    activation: tanh
    normalize_obs: true
    gamma: 0.999
    gae_lambda: 0.98
    n_steps: 4096
    batch_size: 128
    n_epochs: 10
    learning_rate: 1.0e-4
    log_std_init: -3
evaluate:
  episodes: 1000
  c_sweep: 10
  c_sweep_episodes: 1000
