# PPO victim for car-platoon-8 (advshield train --env car-platoon-8 --algo ppo --config THIS)
# Low exploration noise (std exp(-3.5) = 0.03 normalised = 0.3 action units) so that episodes
# are not ended by noise; gamma 0.995 (gamma 0.999 made ending the episode early the better
# deal against a cost of > 1 per step; 0.99 never became safe); learning rate 1e-4 (3e-4
# oscillated between safe and unsafe policies).
hidden: [64, 64]
activation: tanh
n_steps: 4096
batch_size: 128
n_epochs: 10
gamma: 0.995
gae_lambda: 0.98
learning_rate: 1.0e-4
normalize_obs: true
normalize_reward: true
log_std_init: -3.5
checkpoint_interval: 40960
