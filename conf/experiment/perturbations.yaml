# @package _global_
# The README's perturbed row (issue 14's robustness check): cup, cut, fork and hammer, clean,
# with 4 distractors, with the key light moved, and both, three training seeds, reported on the
# report set. Each job is a whole run (the same seed collects and trains the same networks);
# its evaluation carries the perturbation, so the summary gives each its own row.
#
#   python -m srlab -m experiment=perturbations          # 48 runs, two at a time
#   python -m srlab.evaluation.summary outputs/experiments/perturbations/<date>/*
#
# Without -m: one run, cup, clean, seed 0. For a finished run, the same evaluations without
# training: python -m srlab run=<run> phase=eval eval.distractors=4 (or eval.lighting.moved=true).
eval:
  seed: 1000

hydra:
  sweep:
    dir: outputs/experiments/perturbations/${now:%Y-%m-%d_%H-%M-%S}
  sweeper:
    params:
      task: cup,cut,fork,hammer
      eval.distractors: 0,4
      eval.lighting.moved: false,true
      seed: 0,1,2
