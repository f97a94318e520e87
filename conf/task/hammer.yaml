# Grasp the mallet by its handle; strike the button on its base with the head (2 stages).
defaults:
  - base_task
  - _self_

_target_: tasks.hammer.task.HammerTask
name: hammer
keypoints: 8
# The strike tolerates about 3 mm and 5 degrees (python -m srlab.tools.tolerance task=hammer): the
# head's face must enter the housing's opening, 4 cm from the grasp.
reached_position: 0.002
reached_yaw_deg: 3.0
