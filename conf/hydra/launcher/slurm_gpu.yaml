# SLURM through submitit, one GPU per job for training (accelerator auto picks it) and EGL
# rendering through NVIDIA's driver; otherwise as hydra/launcher=slurm.
#   python -m srlab -m experiment=self_replay_table hydra/launcher=slurm_gpu hydra.launcher.partition=gpu
defaults:
  - slurm
  - _self_

gpus_per_node: 1
cpus_per_task: 8
