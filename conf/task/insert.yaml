# Pick the keyed peg up, insert it into the matching hole of the block (2 stages).
defaults:
  - base_task
  - _self_

_target_: tasks.insert.task.InsertTask
name: insert
keypoints: 8
# The hole's 3.5 mm clearance tolerates 2 mm and 5 degrees, not 5 mm or 10 degrees
# (python -m srlab.tools.tolerance task=insert).
reached_position: 0.002
reached_yaw_deg: 3.0
# Test episodes reach the peg still turned by up to about 60 degrees (python diagnosis/yaw_probe.py
# shows which yaw a trained pi_0 aims at); near starts cover +-75.
near_yaw_deg: 150.0
