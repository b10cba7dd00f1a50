# PPO victim for car-platoon-4 (advshield train --env pendulum --algo ppo --config THIS)
hidden: [64, 64]
activation: tanh
n_steps: 2048
batch_size: 64
n_epochs: 10
gamma: 0.99
gae_lambda: 0.95
learning_rate: 3.0e-4
normalize_obs: true
normalize_reward: true
log_std_init: -1.5
checkpoint_interval: 40960
