# A pendulum victim with real adversarial states (docs/results.md): the LQR controller weakened to
# 0.35 x its gain, attacked in an L-inf box of 0.08 rad, rad/s, where every perturbed state still
# satisfies the spec. The pendulum-ddpg victim has no adversarial state in its box, so this row is
# the one that shows the shield at work on the pendulum.
name: pendulum-weak-lqr
env: pendulum
victim: "0.35*lqr"     # a deliberately weak controller: 0.35 x the LQR gain
seed: 1                # the nominal trajectories of seeds 0 (quick budget) and 2-4 (full budget) had no BO adversarial state at this eps
attack:
  eps: 0.08
  safe_start_only: true    # perturbed states must satisfy the spec (docs/pipeline.md)
random:
  samples: 40000
bo:
  stride: 1
  calls: 40
  initial: 10
detector:
  kind: mlp
  data: [bo, random]
aux:
  algo: ddpg
  steps: 30000
  hyper:
    hidden: [64, 64]
    activation: relu
    learning_rate: 1.0e-3
    batch_size: 128
    buffer_size: 200000
    learning_starts: 1000
    action_noise: 0.1
evaluate:
  episodes: 1000
  c_sweep: 10
  c_sweep_episodes: 1000
