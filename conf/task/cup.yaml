# Pick the cup up, place it upright on the plate (2 stages).
defaults:
  - base_task
  - _self_

_target_: tasks.cup.task.CupTask
name: cup
keypoints: 8
