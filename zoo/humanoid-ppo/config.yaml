# PPO victim for humanoid (advshield train --env humanoid --env-opt health=paper --algo ppo --config THIS):
# stable-baselines3's PPO defaults (n_steps 2048, batch 64, 10 epochs, lr 3e-4, clip 0.2) with
# observation and reward normalisation, as rl-baselines3-zoo trains PPO on Humanoid (normalize:
# true, otherwise the defaults). health=paper ends an episode where the paper's spec fails.
hidden: [64, 64]
activation: tanh
normalize_obs: true
normalize_reward: true
checkpoint_interval: 51200
