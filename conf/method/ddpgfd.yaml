# DDPG from demonstrations (the paper's DDPGfD baseline, Vecerik et al. 2017, Nair et al.
# 2018): the run's one demo in a demo buffer, then about 30 minutes of robot time of RL in
# simulation with a sparse success reward, n-step returns and a Q-filtered behaviour-cloning
# loss; each episode begins with an automatic reset, counted as a person's. Actor and critic
# are each a DSAE (the network group's) with an MLP head (srlab/methods/ddpgfd.py).
# Phases: demo, collect (the demo buffer), train (exploration and updates), eval.
defaults:
  - base_ddpgfd
  - _self_

_target_: srlab.methods.ddpgfd.DDPGfD
name: ddpgfd
# Robot seconds of exploration at robot.control_hz: the paper's "around 30 minutes".
exploration_s: 1800
# Control steps per episode; null: a test episode's (task.max_episode_steps, budget.max_episode_steps).
episode_steps: null
# A checkpoint (and the epoch's transitions under replay/) every this many control steps.
epoch_steps: 1000
# One update of actor and critic every update_every control steps, batch_size transitions,
# demo_fraction of them from the demo buffer (Nair et al.'s fixed share).
update_every: 5
batch_size: 32
demo_fraction: 0.25
gamma: 0.99
# Vecerik et al.'s n-step returns (n = 10), their loss beside the 1-step one.
n_step: 10
n_step_weight: 1.0
tau: 0.005
actor_lr: 1.0e-4
critic_lr: 1.0e-3
# Actor loss: q_weight * -Q(s, pi(s)) + bc_weight * BC on the demo where Q(s, a_demo) > Q(s, pi(s)).
q_weight: 1.0e-3
bc_weight: 1.0
q_filter: true
# Gaussian exploration noise, fractions of the limits.
noise_std: 0.2
