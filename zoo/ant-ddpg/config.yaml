# DDPG victim for ant (advshield train --env ant --env-opt health=paper,fall_penalty=100 --algo ddpg --config THIS)
# stable-baselines3's DDPG defaults (lr 1e-3, batch 256, tau 0.005, gamma 0.99, one gradient
# step per env step) with rl-baselines3-zoo's MuJoCo settings (Gaussian noise 0.1, 10,000
# uniform warm-up steps), but 64-64 networks instead of 400-300, as ant-td3 and
# half-cheetah-ddpg. The fall penalty is the one that made the Ant TRPO victim walk and keep
# the spec (zoo/README.md).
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
