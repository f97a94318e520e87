# Pick the cup up, place it upright on the plate (2 stages).
defaults:
  - base_task
  - _self_

_target_: tasks.cup.task.CupTask
name: cup
keypoints: 8
# The cup's grasp tolerates 10 mm and any yaw (python -m srlab.tools.tolerance task=cup).
reached_position: 0.006
reached_yaw_deg: 30.0
