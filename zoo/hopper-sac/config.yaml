# SAC victim for hopper (advshield train --env hopper --env-opt health=paper --algo sac --config THIS)
# stable-baselines3's SAC defaults (lr 3e-4, batch 256, tau 0.005, automatic entropy) with
# rl-baselines3-zoo's 10,000 uniform warm-up steps for Hopper, but 64-64 networks instead of
# 256-256: on 2 CPU cores 256-256 trains at ~110 gradient steps/s (1M steps = 2.5 h), 64-64 at
# ~530 (zoo/README.md).
hidden: [64, 64]
activation: relu
learning_rate: 3.0e-4
batch_size: 256
buffer_size: 1000000
learning_starts: 10000
gamma: 0.99
tau: 0.005
log_interval: 5000
checkpoint_interval: 50000
