# @package _global_
# Time and sample efficiency (the paper's Figure of success against human operator time and
# against datapoints): the demo-hungry methods with the number of operator demos swept, on
# cup, stack and insert, three seeds, report set. Every run records its effort (demos,
# operator seconds, resets, supervised exploration, datapoints trained on); the report draws
# one line per method from them. Self-Replay's and DDPGfD's points (one demo each) come from
# their own tables: pass those sweeps' directories to the report too.
#
#   python -m srlab -m experiment=efficiency             # 108 runs
#   python -m srlab.report outputs/experiments/{efficiency,self_replay_table,ddpgfd_table}/<date> --out <dir>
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
    dir: outputs/experiments/efficiency/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      task: cup,stack,insert
      method: bc,ril,lmp
      method.demos: 1,10,20,30
      seed: 0,1,2
