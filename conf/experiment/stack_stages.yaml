# @package _global_
# The paper's stages experiment: stack with 1, 2 and 4 stages (the paper: 1.00 / 0.90 / 0.80),
# Active Self-Replay, three training seeds, reported on the report set.
#
#   python -m srlab -m experiment=stack_stages           # 9 runs
#
# Without -m: one run, 4 stages, seed 0.
defaults:
  - override /task: stack

eval:
  seed: 1000

hydra:
  sweep:
    dir: outputs/experiments/stack_stages/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      task.stages: 1,2,4
      seed: 0,1,2
