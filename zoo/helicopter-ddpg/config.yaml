# DDPG victim for helicopter (advshield train --env pendulum --algo ddpg --config THIS)
hidden: [64, 64]
activation: relu
learning_rate: 1.0e-3
batch_size: 128
buffer_size: 200000
learning_starts: 1000
gamma: 0.99
tau: 0.005
action_noise: 0.1
log_interval: 2000
checkpoint_interval: 10000
