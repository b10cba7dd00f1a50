# The inverted pendulum (m = l = 1, g = 10) as a continuous-time system file, equal to the
# builtin env `pendulum` except for the names of its variables. Format: docs/linear-systems.md.
kind: linear
name: pendulum-file
description: inverted pendulum, Euler dt = 0.01 s
time: continuous          # x+ = x + dt (A x + B u)
dt: 0.01
A: [[0, 1], [10, 0]]
B: [[0], [1]]
state_names: [theta, theta_dot]
action_names: [torque]
action_bounds: {low: -15, high: 15}
action_clip: all
initial_set: {low: -0.3, high: 0.3}
safe_set: {low: -0.5, high: 0.5}
horizon: 200
cost: {q: 1, r: 0.005, unsafe_reward: -900}
