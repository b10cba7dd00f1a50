# PPO victim for hopper (advshield train --env hopper --algo ppo --config THIS)
# stable-baselines3's PPO defaults (64-64 tanh, n_steps 2048, batch 64, 10 epochs) with
# observation and reward normalisation (rl-baselines3-zoo's `normalize: true`).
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
checkpoint_interval: 40960
