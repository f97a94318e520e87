# Seconds: the whole pipeline on a sliver of data, for tests.
defaults:
  - base_budget
  - _self_

name: smoke
trajectories_per_stage: 4
epochs: 1
batch_size: 32
eval_episodes: 2
max_episode_steps: 150
# 10 robot seconds of RL exploration (method=ddpgfd)
exploration_s: 10
