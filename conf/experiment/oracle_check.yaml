# @package _global_
# The premise check (README "Results"): each task's true bottlenecks (object pose composed with
# the demo's offset) and the demo's replayed interaction, on 50 test configurations.
#
#   python -m srlab -m experiment=oracle_check           # 8 checks, no training
phase: oracle

eval:
  seed: 1000
  episodes: 50

hydra:
  sweep:
    dir: outputs/experiments/oracle_check/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      task: cup,fork,stack,cut,insert,push,pan,hammer
