# Grasp the knife by its handle; lower its blade down through the vegetable's slot (2 stages).
defaults:
  - base_task
  - _self_

_target_: tasks.cut.task.CutTask
name: cut
keypoints: 8
# The blade must come down within ~3 mm and ~2-3 degrees of the slot (python -m srlab.tools.tolerance
# task=cut): the yaw error acts over the 6 cm from the grasp to the blade's middle.
reached_position: 0.0015
reached_yaw_deg: 1.0
