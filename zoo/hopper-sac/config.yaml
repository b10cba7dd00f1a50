# SAC victim for hopper (advshield train --env hopper --algo sac --config THIS)
# stable-baselines3's SAC defaults (256-256 relu, lr 3e-4, batch 256, automatic entropy)
# with rl-baselines3-zoo's 10,000 uniform warm-up steps for Hopper.
hidden: [256, 256]
activation: relu
learning_rate: 3.0e-4
batch_size: 256
buffer_size: 1000000
learning_starts: 10000
gamma: 0.99
tau: 0.005
log_interval: 2000
checkpoint_interval: 10000
