# The default: the jobs of a multirun in parallel on this machine (joblib), two at a time, one
# per core of a laptop; each then uses cpu_count / n_jobs torch threads (srlab/__main__.py).
defaults:
  - joblib
  - _self_

n_jobs: 2
