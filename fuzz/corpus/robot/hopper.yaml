# The builtin `hopper` written as a robot file: the same model and Gymnasium Hopper-v5 rules,
# so its rollouts are the builtin's bit for bit (tests/envs/mujoco_robot_file_test.cc).
# Format: docs/mujoco-robots.md. Use: advshield rollout --env examples/mujoco/hopper.yaml --policy zero
kind: mujoco
name: hopper                 # the builtin's name, so that policies trained on `hopper` accept it
description: the Hopper model and Gymnasium Hopper-v5 rules, from a robot file
model: ../../data/mujoco/hopper.xml
frame_skip: 4
horizon: 1000
torso: torso
floor: floor
observation:
  - {block: qpos, skip: 1}      # qpos without rootx
  - {block: qvel, clip: 10}
reward:
  forward: root_x
  forward_weight: 1
  healthy_reward: 1
  ctrl_cost_weight: 1.0e-3
health: "rootz > 0.7 && rooty > -0.2 && rooty < 0.2 && abs(thigh_joint) < 100 && abs(leg_joint) < 100 &&
  abs(foot_joint) < 100 && abs(v_rootx) < 100 && abs(v_rootz) < 100 && abs(v_rooty) < 100 &&
  abs(v_thigh_joint) < 100 && abs(v_leg_joint) < 100 && abs(v_foot_joint) < 100"
terminates: true
reset_noise:
  qpos: {distribution: uniform, scale: 5.0e-3}
  qvel: {distribution: uniform, scale: 5.0e-3}
spec: "z > 0.8 && abs(pitch) < 1"
