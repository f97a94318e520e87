# @package _global_
# The behavioural-cloning rows of the paper's Table 1: BC, RIL and LMP on 1 and 20 operator
# demos (BC-1/20, RIL-1/20, LMP-1/20), the eight tasks, three seeds, default budget, on the
# report set.
#
#   python -m srlab -m experiment=bc_table               # 144 runs
#   python -m srlab -m experiment=bc_table task=cup,stack,insert   # the issue's first three
#
# Without -m: one run, its first job (cup, bc, 1 demo, seed 0).
defaults:
  - override /method: bc

method:
  demos: 1

eval:
  seed: 1000

hydra:
  sweep:
    dir: outputs/experiments/bc_table/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      task: cup,fork,stack,cut,insert,push,pan,hammer
      method: bc,ril,lmp
      method.demos: 1,20
      seed: 0,1,2
