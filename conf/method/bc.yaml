# Behavioural cloning (the paper's BC-N baseline): the operator demonstrates the whole task
# `demos` times, each in a scene configuration of its own; one DSAE with an MLP head (the
# network group's, as the reaching nets) learns wrist image -> gripper-frame velocity and grip,
# and at test time its output is executed every control step (srlab/methods/bc.py).
# Phases: demo, collect (the operator's demos), train, eval.
defaults:
  - base_bc
  - _self_

_target_: srlab.methods.bc.BehaviouralCloning
name: bc
# The paper's BC-1 and BC-20 (Table 1, where only BC-20 has numbers): method.demos=1|20.
demos: 20
# Share of the demos held out (whole demos) for validation.
val_fraction: 0.1
# A demo the operator fails is given again in a new configuration, at most this often.
max_attempts: 3
