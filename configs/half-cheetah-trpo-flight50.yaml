# half-cheetah-trpo.yaml (the paper's RL auxiliary policy, TRPO from the victim) with the flight
# limit aux.flight_steps: 50 (docs/fallbacks.md "Flight limit"), 100 paired episodes, no C sweep and
# no re-attack. On a copy of the library row's directory (the same attacks, ceiling and detector):
#   cp -r runs/half-cheetah-trpo-plan-library runs/half-cheetah-trpo-flight50
#   advshield run configs/half-cheetah-trpo-flight50.yaml --out runs/half-cheetah-trpo-flight50
# Half-cheetah-trpo row of the paper's Table 1 (docs/results.md): advshield run configs/half-cheetah-trpo.yaml
# eps 0.02 is the paper's HalfCheetah eps. The paper's procedure over our four HalfCheetah
# victims (advshield eps-search --env half-cheetah --policies zoo/half-cheetah-td3/half-cheetah-td3.policy,\
#   zoo/half-cheetah-sac/half-cheetah-sac.policy,zoo/half-cheetah-trpo/half-cheetah-trpo.policy,zoo/half-cheetah-ppo/half-cheetah-ppo.policy --seed 0)
# stops at its first grid points, because every victim already touches the ground from a few
# unperturbed initial states (99.1-99.8% safe): it does not measure what a perturbation does
# there (docs/results.md "HalfCheetah").
# Budgets as the Hopper rows (a 2-core machine): 10,000 random samples, BO on every 10th
# nominal state, the ceiling of up to 200 unsafe BO states, 500 evaluation episodes and 100
# per C value.
name: half-cheetah-trpo-flight50
env: half-cheetah
victim: ../zoo/half-cheetah-trpo/half-cheetah-trpo.policy
seed: 0
attack:
  eps: 0.02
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
  # The paper's RL auxiliary policy on M': TRPO, started from the TRPO victim's weights (an
  # on-policy actor of this robot) with its hyper-parameters (zoo/half-cheetah-trpo/config.yaml).
  algo: trpo
  init: ../zoo/half-cheetah-trpo/half-cheetah-trpo.policy
  steps: 200000
  flight_steps: 50     # 0 = no limit (the paper's shield)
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
  episodes: 100
  c_sweep: 0
  c_sweep_episodes: 100
  reattack: false
