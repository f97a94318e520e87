# SLURM through submitit: each job of a multirun an sbatch job (one array per sweep) on
# cpus_per_task CPUs; the command waits on the login node until all are done, then writes the
# sweep's summary (run it in tmux or screen). Options: hydra.launcher.<key>=... (Hydra's
# submitit plugin: partition, account, qos, constraint, additional_parameters, setup).
#   python -m srlab -m experiment=self_replay_table hydra/launcher=slurm hydra.launcher.partition=cpu
# Rendering needs EGL on the nodes (Mesa's libegl1 libgl1 libegl-mesa0 libgl1-mesa-dri, or
# NVIDIA's on GPU nodes: hydra/launcher=slurm_gpu).
defaults:
  - submitit_slurm
  - _self_

# The default main job (cup) took 499 s on 2 cores, 1736 s when it trains all 48 epochs (a task
# that never stops early, as insert): 4 hours leave room for slow nodes; a run stopped by the
# limit finishes with python -m srlab resume=<job dir>.
timeout_min: 240
cpus_per_task: 8
# Not measured: two default jobs ran side by side on a 24 GiB VM.
mem_gb: 16
# Jobs of one sweep running at once.
array_parallelism: 64
# The name squeue shows.
name: srlab
# Each job's submitit logs (sbatch script, stdout, stderr, pickles) in a folder of its own.
submitit_folder: ${hydra.sweep.dir}/.submitit/%j
