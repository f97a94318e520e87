"""Methods: what a run collects and trains before it is evaluated, and the policy that is
evaluated (:mod:`srlab.evaluation.policy`). Chosen by the ``method`` config group."""
