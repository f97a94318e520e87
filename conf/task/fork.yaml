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
# Half the collector's returns under a random key light of their own (collector.light_share),
# chosen on eval.seed=2000: the holder's stage-1 estimate is a millimetre closer under other
# lights, and the moved light no longer costs fork 10 points (docs/results, 2026-12-22).
light_share: 0.5
