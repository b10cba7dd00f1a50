# f16-ppo with the autopilot's LQR as the shield's fallback policy instead of an auxiliary policy
# trained by RL (docs/results.md). Everything else is configs/f16-ppo.yaml.
name: f16-ppo-lqr-aux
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
  # The autopilot's own LQR low-level controller as the fallback: PPO from random weights does
  # not learn to fly this loop (zoo/README.md), so no RL auxiliary policy is trained here.
  policy: lqr
evaluate:
  episodes: 1000
  c_sweep: 10
  c_sweep_episodes: 1000
