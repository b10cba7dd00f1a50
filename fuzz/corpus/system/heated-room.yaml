# An affine system: a room's temperature T (deg C above 0) and the wall's Tw, heated by a
# radiator u in [0, 3] kW, losing heat to 5 deg C outside air. The affine term c carries the
# outside temperature; the builtin lqr regulates to the equilibrium below (21 deg C), and
# the cost measures the distance from it.
# Safety: the room stays between 18 and 24 deg C, the wall below 30. Format:
# docs/linear-systems.md.
kind: linear
name: heated-room
description: two-node thermal model of a heated room (minutes as time steps)
time: continuous          # x+ = x + dt (A x + B u + c)
dt: 1.0                   # one minute
# dT/dt = -0.02 (T - Tw) - 0.01 (T - 5) + 0.5 u ;  dTw/dt = 0.005 (T - Tw) - 0.005 (Tw - 5)
A: [[-0.03, 0.02], [0.005, -0.01]]
B: [[0.5], [0.0]]
c: [0.05, 0.025]
state_names: [room, wall]
action_names: [heat]
action_bounds: {low: 0, high: 3}
initial_set: {low: [20, 12], high: [22, 14]}
safe_set: {low: [18, -50], high: [24, 30]}
equilibrium: {state: [21, 13], action: 0.64}
horizon: 600
cost: {q: [1, 0], r: 0.1, unsafe_reward: -100}
