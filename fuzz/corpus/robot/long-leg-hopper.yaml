# A user's own robot (docs/mujoco-robots.md): the Hopper with a longer shin and a heavier
# torso (long-leg-hopper.xml), Hopper-v5-style reward, a health rule of its own and a
# safety spec that asks the torso to stay higher than the stock Hopper's.
#   advshield train --env examples/mujoco/long-leg-hopper.yaml --algo ppo --steps 200000 --seed 0 --out runs/llh.policy
#   advshield attack --env examples/mujoco/long-leg-hopper.yaml --policy runs/llh.policy --method bo --eps 0.05 --stride 50 --out runs/llh
kind: mujoco
name: long-leg-hopper
description: Hopper with a 20% longer shin and a 1.5x torso density
model: long-leg-hopper.xml
frame_skip: 4
observation:
  - {block: qpos, skip: 1}
  - {block: qvel, clip: 10}
reward:
  forward: root_x
  healthy_reward: 1
  ctrl_cost_weight: 1.0e-3
health: "rootz > 0.8 && abs(rooty) < 0.25"
reset_noise:
  qpos: {scale: 5.0e-3}
  qvel: {scale: 5.0e-3}
spec: "z > 0.9 && abs(pitch) < 1"
specs:
  upright: "abs(pitch) < 0.5"
attack_filter: [qpos:rootz, qpos:rooty, qpos:thigh_joint, qpos:leg_joint, qpos:foot_joint,
                qvel:rootx, qvel:rootz, qvel:rooty, qvel:thigh_joint, qvel:leg_joint, qvel:foot_joint]
