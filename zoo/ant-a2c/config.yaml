# A2C victim for ant (advshield train --env ant --env-opt health=paper --algo a2c --config THIS):
# stable-baselines3's A2C (RMSprop lr 7e-4, 5-step rollouts, GAE lambda 1) with observation and
# reward normalisation, 64-64 tanh, as rl-baselines3-zoo trains A2C on the MuJoCo robots
# (normalize: true), with one env instead of several.
hidden: [64, 64]
activation: tanh
normalize_obs: true
normalize_reward: true
log_interval: 10000
checkpoint_interval: 100000
