# Random Self-Replay: start poses drawn uniformly around each stage's bottleneck.
defaults:
  - base_collector
  - _self_

_target_: srlab.collectors.collect.RandomCollector
name: random
