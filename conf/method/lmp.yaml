# Latent Motor Plans (the paper's LMP-N baseline, Lynch et al. 2019): BC's operator demos of
# the whole task from `demos` scene configurations; a plan recogniser (bidirectional GRU over a
# window of keypoints and actions) and a plan proposer (from the window's first frame and its
# goal) learn a latent plan space, and a policy acts on the image, the goal and a plan
# (srlab/methods/lmp.py). At test time the proposer's plan every `window` steps, towards the
# last wrist frame of the run's own demo. Phases: demo, collect, train, eval.
defaults:
  - base_lmp
  - _self_

_target_: srlab.methods.lmp.LatentMotorPlans
name: lmp
# The paper's LMP-1 and LMP-20 (Table 1): method.demos=1|20.
demos: 20
val_fraction: 0.1
max_attempts: 3
# Lynch et al.'s kappa = 32 steps per window and per plan.
window: 32
# The window is read every 4th step (8 frames of 32) to fit a 2-core CPU.
stride: 4
latent: 16
beta: 0.01
