# Ray (Hydra's Ray launcher, pip install -e '.[cluster]'): each job a Ray task on a fresh worker
# process. Without an address the sweep starts a Ray instance on this machine and stops it at
# the end; on a Ray cluster: +hydra.launcher.ray.init.address=auto (or ray://<head>:10001).
defaults:
  - ray
  - _self_

ray:
  init:
    # CPUs Ray may use here (null: all), so with remote.num_cpus the jobs that run at once.
    num_cpus: 2
    include_dashboard: false
  remote:
    num_cpus: 1
    # A fresh process per job: nothing carried over from one run to the next (a torch thread
    # count, a wandb service, GPU memory).
    max_calls: 1
