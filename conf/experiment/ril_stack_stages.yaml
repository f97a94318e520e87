# @package _global_
# The stages experiment's baseline: RIL on 10 and 30 operator demos of stack with 1, 2 and 4
# stages (the paper: RIL-10 60 / 40 / 15, RIL-30 90 / 75 / 35), three seeds, on the report set;
# Self-Replay's side is experiment=stack_stages.
#
#   python -m srlab -m experiment=ril_stack_stages       # 18 runs
#
# Without -m: one run, 4 stages, 10 demos, seed 0.
defaults:
  - override /task: stack
  - override /method: ril

method:
  demos: 10

eval:
  seed: 1000

hydra:
  sweep:
    dir: outputs/experiments/ril_stack_stages/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      task.stages: 1,2,4
      method.demos: 10,30
      seed: 0,1,2
