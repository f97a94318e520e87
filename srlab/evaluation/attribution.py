"""Failure attribution: which learned part of the test-time controller failed an episode.

For diagnosis only (the simulator's truth never reaches a real policy). Its partner,
:class:`srlab.methods.oracle_parts.OracleParts`, replaces learned parts of the Self-Replay
controller by ground truth (``eval.oracle``).

- :func:`first_failure` reads an episode's step trace (what was decided against what was true)
  and names the first thing that went wrong:

    dropped_while_reaching          the scene fell back a stage while reaching (a held
                                    object lost, a placed one knocked off), before any
                                    disagreement of the stage network
    stage_wrong                     the stage network disagreed with the scene for
                                    ``STAGE_STEPS`` steps running
    fired_outside_tolerance         r_j fired while the gripper was outside the task's
                                    tolerance, and the replayed interaction failed
    missed_inside_tolerance         inside the tolerance for ``MISSED_STEPS`` steps running
                                    and r_j did not fire
    reach_stalled                   outside the tolerance, commanding almost nothing
                                    (< ``STALL_SPEED`` of the limits) for ``STALL_STEPS`` steps
    reach_timeout                   the step limit came while still reaching
    replay_failed_inside_tolerance  the replay started inside the tolerance and the stage
                                    still failed: the interaction, not the reaching
    physics                         the simulation diverged

"True" alignment is :meth:`srlab.demonstration.demo.Demo.true_bottleneck`'s: for a stage entered holding an
object, the gripper pose that puts that object where the demo had it.
"""

from __future__ import annotations

FAILURE_KINDS = ("dropped_while_reaching", "stage_wrong", "fired_outside_tolerance", "missed_inside_tolerance",
                 "reach_stalled", "reach_timeout", "replay_failed_inside_tolerance", "physics")
STAGE_STEPS = 5
MISSED_STEPS = 10
STALL_STEPS = 10
STALL_SPEED = 0.05


def true_stage(task, robot) -> int:
    """The stage the scene is in: the stages done, the last one once all are."""
    return min(task.progress(robot), task.num_stages - 1)


def first_failure(trace: list[dict], alignments: list[dict], end: str,
                  success: bool) -> dict | None:
    """The first failure of an episode (see the module), or None if it succeeded.

    ``trace``: per control step outside a replay, ``step``, ``stage`` (decided),
    ``true_stage``, ``position_mm``, ``yaw_deg`` and ``below_mm`` (to the decided stage's true
    bottleneck; how far the gripper is below it),
    ``inside`` (within the task's tolerance of it), ``fired``, ``speed`` (the command's
    largest component as a fraction of the limits). ``alignments``: per replay, ``stage``,
    ``step``, ``position_error_mm``, ``yaw_error_deg``, ``inside_tolerance``,
    ``progress_after``.
    """
    if success:
        return None
    if end.startswith("physics"):
        return {"kind": "physics", "stage": trace[-1]["true_stage"] if trace else 0,
                "step": trace[-1]["step"] if trace else 0}
    runs = {"stage": 0, "inside": 0, "stall": 0}
    replays = iter(alignments)
    previous = None
    for t in trace:
        if previous is not None and not previous["fired"] and t["true_stage"] < previous["true_stage"]:
            return {"kind": "dropped_while_reaching", "stage": previous["true_stage"],
                    "step": t["step"], "position_error_mm": previous["position_mm"],
                    "below_mm": previous.get("below_mm")}
        previous = t
        runs["stage"] = runs["stage"] + 1 if t["stage"] != t["true_stage"] else 0
        if runs["stage"] >= STAGE_STEPS:
            return {"kind": "stage_wrong", "stage": t["true_stage"], "decided": t["stage"],
                    "step": t["step"] - STAGE_STEPS + 1}
        if t["fired"]:
            replay = next(replays)
            if replay["progress_after"] <= replay["stage"]:
                kind = ("replay_failed_inside_tolerance" if replay["inside_tolerance"]
                        else "fired_outside_tolerance")
                return {"kind": kind, "stage": replay["stage"], "step": replay["step"],
                        "position_error_mm": replay["position_error_mm"],
                        "yaw_error_deg": replay["yaw_error_deg"]}
            runs = {"stage": 0, "inside": 0, "stall": 0}
            continue
        runs["inside"] = runs["inside"] + 1 if t["inside"] else 0
        if runs["inside"] >= MISSED_STEPS:
            return {"kind": "missed_inside_tolerance", "stage": t["stage"],
                    "step": t["step"] - MISSED_STEPS + 1}
        runs["stall"] = runs["stall"] + 1 if (not t["inside"] and t["speed"] < STALL_SPEED) else 0
        if runs["stall"] >= STALL_STEPS:
            return {"kind": "reach_stalled", "stage": t["stage"],
                    "step": t["step"] - STALL_STEPS + 1, "position_error_mm": t["position_mm"],
                    "yaw_error_deg": t["yaw_deg"]}
    last = trace[-1] if trace else {"stage": 0, "step": 0, "position_mm": None, "yaw_deg": None}
    return {"kind": "reach_timeout", "stage": last["stage"], "step": last["step"],
            "position_error_mm": last["position_mm"], "yaw_error_deg": last["yaw_deg"]}


def failure_counts(records: list[dict]) -> dict[str, dict[str, int]]:
    """Per failure kind, the episodes it ended first, per stage: ``{kind: {stage: n}}``."""
    counts: dict[str, dict[str, int]] = {}
    for r in records:
        failure = r.get("first_failure")
        if failure:
            per_stage = counts.setdefault(failure["kind"], {})
            per_stage[str(failure["stage"])] = per_stage.get(str(failure["stage"]), 0) + 1
    return counts
