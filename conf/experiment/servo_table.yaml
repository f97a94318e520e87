# @package _global_
# The one-demonstration servoing rows of the paper's Table 1: FlowControl and SIFT on the
# eight tasks, demo seeds 0, 1, 2, on the report set (nothing is trained).
#
#   python -m srlab -m experiment=servo_table            # 48 runs
#   python -m srlab.evaluation.summary outputs/experiments/servo_table/<date>/*
#
# Without -m: one run, its first job (cup, flowcontrol, seed 0).
defaults:
  - override /method: flowcontrol

eval:
  seed: 1000

hydra:
  sweep:
    dir: outputs/experiments/servo_table/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      task: cup,fork,stack,cut,insert,push,pan,hammer
      method: flowcontrol,sift
      seed: 0,1,2
