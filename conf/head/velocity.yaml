# The paper's heads: pi_j outputs the reaching velocity, r_j classifies "bottleneck reached".
defaults:
  - base_head
  - _self_

_target_: srlab.learning.heads.VelocityHead
name: velocity
