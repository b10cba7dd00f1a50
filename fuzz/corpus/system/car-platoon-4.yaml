# The 4-car platoon written as a user's system file: the same model as the builtin env
# `car-platoon-4`, so it reproduces its rollouts bit for bit (and the zoo's car-platoon-4
# victims load on it, because the name is the same). Format: docs/linear-systems.md.
#
# State (deviations from the operating point [20, 1, 0, 1, 0, 1, 0]): x0 the lead car's
# speed, x1/x3/x5 the gaps, x2/x4/x6 the relative speeds. Actions: the four accelerations.
kind: linear
name: car-platoon-4
description: 4-car platoon, discrete time (dt = 0.1 s folded into A and B)
time: discrete            # x+ = A x + B u
dt: 0.1
A: [[1, 0,   0, 0,   0, 0,   0],
    [0, 1, 0.1, 0,   0, 0,   0],
    [0, 0,   1, 0,   0, 0,   0],
    [0, 0,   0, 1, 0.1, 0,   0],
    [0, 0,   0, 0,   1, 0,   0],
    [0, 0,   0, 0,   0, 1, 0.1],
    [0, 0,   0, 0,   0, 0,   1]]
B: [[0.1,    0,    0,    0],
    [  0,    0,    0,    0],
    [0.1, -0.1,    0,    0],
    [  0,    0,    0,    0],
    [  0,  0.1, -0.1,    0],
    [  0,    0,    0,    0],
    [  0,    0,  0.1, -0.1]]
action_bounds: {low: -10, high: 10}
action_clip: all          # VRL's rule: clip only when every action is beyond the same bound
initial_set: {low: -0.1, high: 0.1}
safe_set: {low: [-2, -0.5, -0.35, -0.5, -1, -0.5, -1], high: [2, 0.5, 0.35, 0.5, 1, 0.5, 1]}
horizon: 1000
cost: {q: 1, r: 0.0005, unsafe_reward: -900}
