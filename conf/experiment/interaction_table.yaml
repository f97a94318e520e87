# @package _global_
# The paper's appendix table: each stage's interaction replayed (the method) against a BC
# policy learnt from 10 operator demos that start near the bottleneck
# (srlab/methods/learned_interaction.py), on cup, cut, insert and stack, three training seeds,
# reported on the report set (paper: replayed 90/70/80/80, learned 90/80/70/80).
#
#   python -m srlab -m experiment=interaction_table      # 24 runs
#   python -m srlab.report outputs/experiments/interaction_table/<date> --out <dir>
#
# Each job is a whole run. For a finished Self-Replay run, the learned interaction without
# training the reaching networks again: python -m srlab run=<run> phase=eval eval.interaction=learned
eval:
  seed: 1000

hydra:
  sweep:
    dir: outputs/experiments/interaction_table/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      task: cup,cut,insert,stack
      eval.interaction: replay,learned
      seed: 0,1,2
