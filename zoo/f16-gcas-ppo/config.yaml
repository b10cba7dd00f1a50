# PPO fine-tuning of the LQR clone (bc.yaml) with env option reward=survive (1 per step inside the
# flight limits, -10 outside); see zoo/README.md.
hidden: [64, 64]
activation: tanh
normalize_obs: true
normalize_reward: false
gamma: 0.999
gae_lambda: 0.98
n_steps: 4096
batch_size: 128
n_epochs: 10
learning_rate: 0.0001
log_std_init: -3
