# Minutes on a 2-core laptop CPU.
defaults:
  - base_budget
  - _self_

name: default
trajectories_per_stage: 150
epochs: 12
batch_size: 64
eval_episodes: 20
