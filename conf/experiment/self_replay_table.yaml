# @package _global_
# The Self-Replay rows of the paper's Table 1 (README "Results"): the eight tasks, Active and
# Random Self-Replay, three training seeds, default budget, reported on the report set.
#
#   python -m srlab -m experiment=self_replay_table      # 48 runs, two at a time
#   python -m srlab.evaluation.summary outputs/experiments/self_replay_table/<date>/*
#
# Without -m: one run, its first job (cup, active, seed 0).
eval:
  seed: 1000

hydra:
  sweep:
    dir: outputs/experiments/self_replay_table/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      task: cup,fork,stack,cut,insert,push,pan,hammer
      collector: active,random
      seed: 0,1,2
