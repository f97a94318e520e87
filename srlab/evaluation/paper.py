"""The Self-Replay paper's numbers (real robot, success %), to print beside ours, keyed by
the method's name in results.json (:meth:`srlab.methods.method.Method.key`)."""

TASKS = ("cup", "fork", "stack", "cut", "insert", "push", "pan", "hammer")
TABLE1 = {
    "flowcontrol": dict(zip(TASKS, (40, 24, 13, 5, 6, 13, 12, 18))),
    "sift": dict(zip(TASKS, (8, 0, 0, 0, 0, 0, 0, 3))),
    # Behavioural cloning on 20 demos (method=bc method.demos=20, srlab/methods/bc.py); the
    # paper gives no number for BC-1 (every baseline fails with one demo, the text says).
    "bc_20": dict(zip(TASKS, (30, 25, 12, 7, 8, 25, 28, 42))),
    "self_replay_random": {"cup": 83, "fork": 63, "stack": 58, "cut": 57, "insert": 77, "push": 63,
               "pan": 62, "hammer": 62},
    "self_replay_active": {"cup": 88, "fork": 83, "stack": 73, "cut": 73, "insert": 73, "push": 77,
               "pan": 73, "hammer": 73},
}
# Table 1's stack has all 4 stages; the stages experiment (Active Self-Replay, its own test
# set of 10 configurations) stops it after 1 (grasp A) or 2 (A on the pad); its 4-stage 80 is
# not used, Table 1's number stands for the full task. The paper gives no Random number for it.
STACK_STAGES = {"self_replay_active": {1: 100, 2: 90}}
STACK_STAGES_DEFAULT = 4


def paper_success(method: str, task: str, stages: int | None = None) -> float | None:
    """The paper's success rate (0..1) for a method and task, if it has one: Table 1, or
    for stack with fewer than its 4 stages the stages experiment."""
    if task == "stack" and stages is not None and stages != STACK_STAGES_DEFAULT:
        value = STACK_STAGES.get(method, {}).get(stages)
    else:
        value = TABLE1.get(method, {}).get(task)
    return None if value is None else value / 100
