# @package _global_
# Success against frames collected per stage, random against active (the curve the paper's
# Active claim rests on): the random collector's budget (budget.trajectories_per_stage returns
# per stage) sets the frames, and the active collector spends as many
# (collector.frames_per_stage null), on cup, stack and insert, three training seeds, report set.
# The report plots success against the dataset's frames per stage, a line per collector.
#
#   python -m srlab -m experiment=frames_curve           # 72 runs
#   python -m srlab.report outputs/experiments/frames_curve/<date> --out <dir>
eval:
  seed: 1000

hydra:
  sweep:
    dir: outputs/experiments/frames_curve/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      task: cup,stack,insert
      collector: active,random
      budget.trajectories_per_stage: 25,50,100,150
      seed: 0,1,2
