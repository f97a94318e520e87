# Push block 1 into its goal zone, then block 2 into its zone (2 stages).
defaults:
  - base_task
  - _self_

_target_: tasks.push.task.PushTask
name: push
keypoints: 12
max_episode_steps: 800
# The push tolerates 10 mm and 5 degrees, fails at 15 mm and 10 degrees (python -m srlab.tools.tolerance task=push).
reached_position: 0.005
reached_yaw_deg: 3.0
