# TD3 victim for half-cheetah (advshield train --env half-cheetah --env-opt health=paper --algo td3 --config THIS)
# stable-baselines3's TD3 defaults (lr 1e-3, batch 256, tau 0.005, policy delay 2, target noise
# 0.2 clipped at 0.5) with rl-baselines3-zoo's HalfCheetah settings (Gaussian noise 0.1, 10,000
# uniform warm-up steps), but 64-64 networks instead of 400-300, as for hopper-td3, so that 1M
# steps fit in well under an hour on one core. health=paper ends an episode where the paper's
# spec fails (a thigh or shin touches the ground, or |pitch| >= 1), so training sees the spec.
hidden: [64, 64]
activation: relu
learning_rate: 1.0e-3
batch_size: 256
buffer_size: 1000000
learning_starts: 10000
gamma: 0.99
tau: 0.005
action_noise: 0.1
log_interval: 5000
checkpoint_interval: 50000
