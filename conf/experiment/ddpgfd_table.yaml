# @package _global_
# The RL-from-demonstration row of the paper's Table 1: DDPGfD on the eight tasks, seeds 0, 1,
# 2, on the report set; each run explores method.exploration_s (1800) robot seconds, about
# 48 minutes of a 2-core machine by the method's own estimate (srlab/methods/ddpgfd.py).
#
#   python -m srlab -m experiment=ddpgfd_table           # 24 runs
#   python -m srlab.evaluation.summary outputs/experiments/ddpgfd_table/<date>/*
#
# Without -m: one run, its first job (cup, seed 0).
defaults:
  - override /method: ddpgfd

eval:
  seed: 1000

hydra:
  sweep:
    dir: outputs/experiments/ddpgfd_table/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      task: cup,fork,stack,cut,insert,push,pan,hammer
      seed: 0,1,2
