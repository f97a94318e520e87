# srlab: one YAML-defined Self-Replay experiment.
#
# defaults, in order:
#   task:      which task (conf/task/*.yaml; scenes under tasks/)
#   robot:     the robot backend (conf/robot/*.yaml)
#   method:    what is collected, trained and run at test time: self_replay (the paper) |
#              flowcontrol | sift (one-demonstration baselines: demo and eval only) |
#              bc (behavioural cloning on method.demos operator demos) | ril | lmp |
#              ddpgfd (RL from the one demo, method.exploration_s robot seconds)
#   collector: how the robot collects its own data: random | active (Self-Replay)
#   network:   the DSAE networks and their training: dsae (per net, the paper) | dsae_shared
#   head:      what the reaching nets output: pose_log (default) | pose | velocity (the paper)
#   budget:    how much robot time and compute to spend: smoke | default | paper
#   logger:    where metrics go: wandb (offline) | csv | none
#   experiment: a results table's runs, stated as deltas and a sweep (conf/experiment/*.yaml;
#              python -m srlab -m experiment=<name>); null: none
defaults:
  - base_config
  - task: cup
  - robot: mujoco_gripper
  - method: self_replay
  - collector: active
  - network: dsae
  - head: pose_log
  - budget: default
  - logger: wandb
  - _self_
  # (after _self_: an experiment's values replace the ones below)
  - experiment: null
  # Multiruns (-m): local runs two jobs at a time, one per core of a laptop (joblib);
  # slurm | slurm_gpu (submitit) | ray_local on a cluster (conf/hydra/launcher/).
  - override hydra/launcher: local

# Every random draw of a run derives from this seed, except the test set (eval.seed).
seed: 0
# all | demo | collect | train | eval | oracle
phase: all
# A finished run directory to train on: its demo and collected data, linked into this run's
# directory (the collection's settings must match this run's). null: collect our own.
data_from: null

# Where the networks train (Lightning's Trainer arguments): accelerator auto | cpu | gpu;
# devices > 1 with strategy ddp_spawn: a process per device, each on budget.batch_size / devices
# frames of every step; frames auto | memory | mapped: where training reads the frames from;
# precision 32-true | 16-mixed | bf16-mixed (srlab/config/run.py: TrainerConfig).
trainer:
  accelerator: auto
  devices: 1
  strategy: auto
  frames: auto
  precision: 32-true

eval:
  episodes: ${budget.eval_episodes}
  # Test configurations are drawn from this seed, in a stream disjoint from the demo's.
  seed: 1000
  videos: 2
  # Test-time perturbations that training never sees (srlab/sim/perturb.py).
  # Extra objects of shapes and colours no task uses, placed around the task's objects.
  distractors: 0
  lighting:
    # true: the key light from azimuth/elevation (deg), brightness and headlight scaled.
    moved: false
    azimuth_deg: 200.0
    elevation_deg: 35.0
    brightness: 1.6
    headlight: 0.6
  # true: once per episode, right after a stage completes, undo it.
  disturbance: false

hydra:
  run:
    dir: outputs/${task.name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.num}
  callbacks:
    # summary.md and summary.csv across the jobs, in the sweep directory.
    multirun_summary:
      _target_: callbacks.multirun_summary.MultirunSummary
  job:
    chdir: false
  # Each command's composed config under a folder of its own: a later command on the same
  # run directory (an evaluation, a resume) never overwrites what an earlier one recorded.
  output_subdir: .hydra/${now:%Y-%m-%d_%H-%M-%S-%f}
  job_logging:
    formatters:
      console:
        format: "[%(asctime)s] %(message)s"
        datefmt: "%H:%M:%S"
    handlers:
      console:
        formatter: console
    # Libraries' start-up lines that tell the user nothing (PyOpenGL's missing accelerate
    # module, matplotlib's font cache); their warnings still show. Lightning's: srlab/learning/train.py.
    loggers:
      OpenGL:
        level: WARNING
      matplotlib:
        level: WARNING
