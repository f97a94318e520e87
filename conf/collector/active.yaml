# Active Self-Replay (srlab/collectors/active.py): random returns first, then rounds of training and a
# cross-entropy search for the start poses where the networks err most, every candidate
# visited by the robot and recorded, until no error exceeds error_threshold (delta_err) or
# the frame budget (by default what collector=random collects) is spent.
defaults:
  - base_active
  - _self_

_target_: srlab.collectors.active.ActiveCollector
name: active
random_cycles: 75
population: 8
elites: 3
iterations: 2
returns_per_round: 8  # visits=tour only
error_threshold: 0.01
epochs_per_round: 2
# relative: errors weighed by how close the bottleneck is; absolute: the same everywhere.
error_metric: relative
# Copies of each candidate's image with the other objects shuffled, its error averaged over
# them: what the networks would get wrong once the other objects stand elsewhere.
shuffled_views: 2
# return: each candidate starts a recorded return (the drive out unrecorded, as for a random
# start); tour: one recorded drive through the candidates, then returns from the worst.
visits: return
