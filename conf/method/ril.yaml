# Relay Imitation Learning (the paper's RIL-N baseline, Gupta et al. 2019): BC's operator demos
# of the whole task from `demos` scene configurations; a high level proposes a subgoal (in the
# DSAE's keypoints) towards the goal image every `replan_every` steps and a low level acts
# towards it, both learnt with relay relabelling (srlab/methods/ril.py). The goal at test time
# is the last wrist frame of the run's own demo. Phases: demo, collect, train, eval.
defaults:
  - base_ril
  - _self_

_target_: srlab.methods.ril.RelayImitation
name: ril
# The paper's RIL-1 and RIL-20 (Table 1), RIL-10 and RIL-30 (stack's stages): method.demos=N.
demos: 20
val_fraction: 0.1
max_attempts: 3
# Gupta et al.'s high level decides every H = 30 steps; the low level's window is as long (a choice).
replan_every: 30
low_window: 30
# The high level's window; null: to the end of the demo (the test-time goal is a demo's end).
high_window: null
