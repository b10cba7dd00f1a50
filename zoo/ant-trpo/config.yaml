# The TRPO victim for ant (zoo/README.md):
#   advshield train --env ant --env-opt health=paper,fall_penalty=100 --algo trpo --steps 1000000 --seed 0 --config THIS
# (the runs with health=paper alone and with penalties 50, 200 and 500: zoo/README.md)
# Close to rl-baselines3-zoo's TRPO settings for the MuJoCo robots (observation and reward
# normalisation, 2 x 1024 steps per rollout, critic batch 128 and lr 1e-3, 20 critic epochs,
# 25 conjugate-gradient steps, damping 0.1, gamma 0.99, GAE 0.95), with one env of 2048 steps
# per rollout instead of two of 1024.
hidden: [64, 64]
activation: tanh
n_steps: 2048
batch_size: 128
gamma: 0.99
gae_lambda: 0.95
learning_rate: 1.0e-3
n_critic_updates: 20
cg_max_steps: 25
cg_damping: 0.1
target_kl: 0.01
normalize_obs: true
normalize_reward: true
checkpoint_interval: 51200
