# PPO victim for half-cheetah (advshield train --env half-cheetah --env-opt health=paper,fall_penalty=500 --algo ppo --config THIS;
# health-only.policy, the earlier run, used health=paper alone: 78.8% safe):
# close to rl-baselines3-zoo's tuned HalfCheetah PPO (n_steps 512, batch 64, 20 epochs, gamma
# 0.98, GAE 0.92, lr 2.0633e-5, entropy 0.000401762, clip 0.1, grad norm 0.8, vf 0.58096,
# log std -2, no orthogonal init, 256-256 relu, observation and reward normalisation).
hidden: [256, 256]
activation: relu
n_steps: 512
batch_size: 64
n_epochs: 20
gamma: 0.98
gae_lambda: 0.92
learning_rate: 2.0633e-5
ent_coef: 0.000401762
clip_range: 0.1
max_grad_norm: 0.8
vf_coef: 0.58096
log_std_init: -2
ortho_init: false
normalize_obs: true
normalize_reward: true
checkpoint_interval: 51200
