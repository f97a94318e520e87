# Weights & Biases, offline: runs are written under the run directory; `wandb sync` uploads.
defaults:
  - base_logger
  - _self_

_target_: lightning.pytorch.loggers.WandbLogger
name: wandb
kwargs:
  offline: true
  project: srlab
