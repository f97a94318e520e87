# Self-Replay (the paper): the operator's one demo, the robot's own data from the collector
# group, the DSAE networks of the network and head groups, and at test time the controller
# that reaches each stage's bottleneck and replays its interaction (srlab/methods/self_replay.py).
defaults:
  - base_method
  - _self_

_target_: srlab.methods.self_replay.SelfReplay
name: self_replay
