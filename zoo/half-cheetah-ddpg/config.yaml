# DDPG victim for half-cheetah (advshield train --env half-cheetah --env-opt health=paper --algo ddpg --config THIS)
# stable-baselines3's DDPG defaults (lr 1e-3, batch 256, tau 0.005, gamma 0.99, one gradient
# step per env step) with rl-baselines3-zoo's HalfCheetah settings (Gaussian noise 0.1, 10,000
# uniform warm-up steps), but 64-64 networks instead of 400-300, as half-cheetah-td3, so that
# 1M steps fit in under an hour on one core. health=paper ends an episode where the paper's
# spec fails, so training sees the spec.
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
