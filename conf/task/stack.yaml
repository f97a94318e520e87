# Stack cubes in order: grasp A; place A on the pad; grasp B; place B on A.
# stages: 1 (grasp A), 2 (A on the pad) or 4 (and B on A).
defaults:
  - base_stack
  - _self_

_target_: tasks.stack.task.StackTask
name: stack
stages: 4
keypoints: 12
max_episode_steps: 1000
# Stacking tolerates about 5 mm and 30 degrees (python -m srlab.tools.tolerance task=stack).
reached_position: 0.004
reached_yaw_deg: 15.0
