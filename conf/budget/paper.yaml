# The paper's scale: hours on a CPU, best on a GPU.
defaults:
  - base_budget
  - _self_

name: paper
trajectories_per_stage: 400
epochs: 100
batch_size: 128
eval_episodes: 20
