# car-platoon-4-ddpg with the linear MPC (aux.policy: mpc, docs/fallbacks.md) as the shield's fallback
# instead of an RL-trained auxiliary policy or the LQR. Everything else is car-platoon-4-ddpg.yaml,
# but a smaller C sweep (the MPC plans one LP per shielded step).
name: car-platoon-4-ddpg-mpc-aux
env: car-platoon-4
victim: ../zoo/car-platoon-4-ddpg/car-platoon-4-ddpg.policy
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
features:
  enabled: true
  fractions: [0.3]     # BO re-attacks on the top dims by forest MDI
detector:
  kind: mlp
  data: [bo, random]
aux:
  policy: mpc            # the linear MPC fallback (docs/fallbacks.md): LP over 20 steps with the spec as constraints
  # hyper-parameters of the victim (zoo/car-platoon-4-ddpg/config.yaml): the platoons need small, precise actions
  algo: ddpg
  steps: 100000
  hyper:
    hidden: [64, 64]
    activation: relu
    learning_rate: 1.0e-3
    batch_size: 256
    buffer_size: 200000
    learning_starts: 0
    action_noise: 0.02
    normalize_obs: true
evaluate:
  episodes: 1000
  c_sweep: 4             # 4 points x 300 episodes: the MPC costs ~1 ms per shielded step (docs/benchmarks.md)
  c_sweep_episodes: 300
  reattack: false        # the BO re-attack of the MPC shield (40,000 rollouts) takes about 40 CPU-minutes here
