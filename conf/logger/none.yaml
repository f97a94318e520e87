# No metrics logger; results.json is still written.
defaults:
  - base_logger
  - _self_

_target_: null
name: none
