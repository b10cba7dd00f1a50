# half-cheetah-ddpg/config.yaml with a fifth of its Gaussian action noise (0.02 instead of rl-zoo's 0.1): session 23
hidden: [64, 64]
activation: relu
learning_rate: 1.0e-3
batch_size: 256
buffer_size: 1000000
learning_starts: 10000
gamma: 0.99
tau: 0.005
action_noise: 0.02
log_interval: 5000
checkpoint_interval: 50000
