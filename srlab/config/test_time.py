"""Which config keys only change how a trained run is evaluated (the test-time ones), and the
flat ``group.key`` names they are given in: read by the commands that check a run directory
(:mod:`srlab.run_dir`) and by the evaluation labels (:mod:`srlab.evaluation.labels`), which
must not import the training stack to read a record."""

from __future__ import annotations

# Config keys that only change how a trained run is evaluated: a later evaluation may set them
# differently from the run's own config (and its record says so). Every other key describes
# the run itself and must match what the run directory was made with.
TEST_TIME_KEYS = ("phase", "logger", "eval", "budget.eval_episodes", "budget.max_episode_steps",
                  "network.reached_threshold", "network.reached_agreement", "network.stage_gate",
                  "network.stage_back_steps", "network.replay_agree", "network.grasp_check_mm",
                  "network.reached_frames", "network.height", "network.yaw_prior",
                  "network.yaw_prior_within_deg", "head.reached_threshold")
# Test-time keys added after runs were made whose default is not what those runs did: the
# value that does what they did (a run recorded without the key had it).
TEST_TIME_BEFORE = {"network.yaw_prior": "none", "network.replay_agree": "none",
                    "network.grasp_check_mm": 0.0}
# The same for keys that describe the run itself: what a run recorded without the key was made
# with (the net's input as rendered: every run before network.input_norm existed).
MADE_BEFORE = {"network.input_norm": "none"}
# Keys that describe the run and that a run recorded without had at another key's value (the
# stage net's input normalised as every net's, before network.stage_input_norm existed).
MADE_LIKE = {"network.stage_input_norm": "network.input_norm"}
# Keys that describe the run whose null means another key's value (the collector's key over the
# task's): a run is compared with the present defaults on the value it took effect with.
NULL_MEANS = {"collector.light_share": "task.light_share",
              "collector.near_yaw_deg": "task.near_yaw_deg"}


def in_effect(config: dict) -> dict:
    """``config`` (flat) with each key of :data:`NULL_MEANS` that is null at the value it
    stands for: a run recorded with ``collector.light_share=0.0`` before the key could be null
    is a run of today's null on a task whose ``task.light_share`` is 0."""
    out = dict(config)
    for key, source in NULL_MEANS.items():
        if key in out and out[key] is None and source in out:
            out[key] = out[source]
    return out


def flat(value, prefix: str = "") -> dict:
    """Nested dicts as one dict of dotted keys (``{"task": {"name": "cup"}}``: ``task.name``)."""
    if isinstance(value, dict):
        out = {}
        for k, v in value.items():
            out.update(flat(v, f"{prefix}{k}."))
        return out
    return {prefix[:-1]: value}


def under(key: str, prefixes) -> bool:
    """``key`` is one of ``prefixes`` or inside one of them (``eval`` holds ``eval.seed``)."""
    return any(key == k or key.startswith(k + ".") for k in prefixes)


def is_test_time(key: str) -> bool:
    return under(key, TEST_TIME_KEYS)
