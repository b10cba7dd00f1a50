# DDPG victim for car-platoon-8 (advshield train --env car-platoon-8 --algo ddpg --config THIS)
# Small learning rate (1e-3 saturates the actor within the first episodes: |u| near the
# +-10 bounds, episodes of ~20 steps); raw observations; 10,000 uniform warm-up steps
# (harmless here: with dt = 0.01 s they end episodes only after ~50 steps).
# Training is not monotone: the policy is safe everywhere at 160k steps, not at 180k/200k.
hidden: [64, 64]
activation: relu
learning_rate: 1.0e-4
batch_size: 256
buffer_size: 300000
learning_starts: 10000
gamma: 0.99
tau: 0.005
action_noise: 0.1
normalize_obs: false
log_interval: 2000
checkpoint_interval: 20000
