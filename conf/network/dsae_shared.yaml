# One DSAE feeds every head: fewer parameters and one encoder pass per control step.
defaults:
  - dsae
  - _self_

name: dsae_shared
shared_encoder: true
# (one encoder sees one image: the stage head cannot have a smaller one)
stage_downsample: 1
stage_input_norm: null
