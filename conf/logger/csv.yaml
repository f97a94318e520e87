# Plain CSV files under the run directory.
defaults:
  - base_logger
  - _self_

_target_: lightning.pytorch.loggers.CSVLogger
name: csv
kwargs:
  name: csv
