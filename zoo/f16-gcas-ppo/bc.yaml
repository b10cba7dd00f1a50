# Behaviour cloning of the F16's LQR low-level controller: the starting point of f16-gcas-ppo.
hidden: [64, 64]
activation: tanh
normalize_obs: true
learning_rate: 0.001
batch_size: 256
n_epochs: 60
action_noise: 0.02
