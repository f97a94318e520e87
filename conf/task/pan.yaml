# Grasp the pan by its handle and lift it; place it flat on the burner (2 stages).
defaults:
  - base_task
  - _self_

_target_: tasks.pan.task.PanTask
name: pan
keypoints: 8
# The place tolerates 5 mm (0.90 at 10 mm) and 10 degrees, not 20 (python -m srlab.tools.tolerance task=pan).
reached_position: 0.004
reached_yaw_deg: 5.0
