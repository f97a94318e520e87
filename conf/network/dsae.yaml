# The paper's networks: a stage-recognition net, and per stage a bottleneck-reaching and a
# bottleneck-reached net, each a Deep Spatial Autoencoder (K = task.keypoints) with an MLP head.
defaults:
  - base_network
  - _self_

_target_: srlab.learning.learner.SelfReplayModule
name: dsae
shared_encoder: false
# Every net's encoder (srlab/learning/networks.py); the module adds the task's keypoints and
# the robot's image size.
encoder:
  _target_: srlab.learning.networks.DSAE
  recon_size: 32
  channels: [32, 32]
