# @package _global_
# Disturbance recovery per task (not in the paper): in every test episode one completed stage
# is undone (a held object dropped at a free spot, a placed object moved back; srlab/sim/perturb.py),
# and the policy must notice and redo it. The eight tasks, three training seeds, report set.
#
#   python -m srlab -m experiment=disturbance            # 24 runs
#   python -m srlab.report outputs/experiments/disturbance/<date> --out <dir>
#
# For a finished run, the same evaluation without training: python -m srlab run=<run>
# phase=eval eval.disturbance=true
eval:
  seed: 1000
  disturbance: true

hydra:
  sweep:
    dir: outputs/experiments/disturbance/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      task: cup,fork,stack,cut,insert,push,pan,hammer
      seed: 0,1,2
