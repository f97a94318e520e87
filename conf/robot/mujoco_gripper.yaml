# Floating parallel-jaw gripper on a mocap weld, wrist camera, velocity control in its own frame.
defaults:
  - base_robot
  - _self_

_target_: srlab.sim.robot.MujocoGripper
control_hz: 20
physics_timestep: 0.002
max_linear_speed: 0.10
max_yaw_rate: 0.8
