# Pick the toy fork up by its handle, lay it into its holder between the clamps (2 stages).
defaults:
  - base_task
  - _self_

_target_: tasks.fork.task.ForkTask
name: fork
keypoints: 8
# The holder (4 mm clearance across, 5 mm along) tolerates 2 mm and 5 degrees, not 5 mm or 10
# degrees (python -m srlab.tools.tolerance task=fork).
reached_position: 0.002
reached_yaw_deg: 3.0
