# Second stage of the PPO victim for hopper (zoo/README.md):
#   advshield train --env hopper --env-opt health=paper --algo ppo --init zoo/hopper-ppo/stage1.policy \
#     --steps 2000000 --seed 0 --config THIS
# rl-baselines3-zoo's tuned Hopper PPO settings (n_steps 512, batch 32, 5 epochs, gamma 0.999,
# GAE lambda 0.99, lr 9.80828e-5, entropy 0.00229519, vf 0.835671, grad norm 0.7, log std -2,
# no orthogonal init), kept at stage 1's 64-64 tanh network (the zoo uses 256-256 relu).
# The first second stage (zoo/hopper-ppo/v1-config.yaml) used stable-baselines3's defaults.
hidden: [64, 64]
activation: tanh
n_steps: 512
batch_size: 32
n_epochs: 5
gamma: 0.999
gae_lambda: 0.99
learning_rate: 9.80828e-5
ent_coef: 0.00229519
vf_coef: 0.835671
max_grad_norm: 0.7
clip_range: 0.2
log_std_init: -2
ortho_init: false
normalize_obs: true
normalize_reward: true
checkpoint_interval: 51200
