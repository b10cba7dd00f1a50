# DDPG victim for car-platoon-4 (advshield train --env car-platoon-4 --algo ddpg --config THIS)
# Small exploration noise and no uniform warm-up: noise 0.1 or uniform actions (+-10 here)
# leave the +-0.35..0.5 safe box within a few steps.
hidden: [64, 64]
activation: relu
learning_rate: 1.0e-3
batch_size: 256
buffer_size: 200000
learning_starts: 0
gamma: 0.99
tau: 0.005
action_noise: 0.02
normalize_obs: true
log_interval: 1000
checkpoint_interval: 10000
