# SAC victim for humanoid (advshield train --env humanoid --env-opt health=paper --algo sac --config THIS)
# stable-baselines3's SAC defaults (lr 3e-4, batch 256, tau 0.005, automatic entropy) with
# rl-baselines3-zoo's 10,000 uniform warm-up steps, but 64-64 networks instead of 256-256, as for
# the other MuJoCo SAC victims (256-256 trains about 5x slower on this machine). health=paper
# ends an episode where the paper's spec fails (the torso leaves 1 < z < 2).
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
