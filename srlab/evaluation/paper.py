"""The Self-Replay paper's numbers (real robot, success %), to print beside ours, keyed by
the method's name in results.json (:meth:`srlab.methods.method.Method.key`)."""

TASKS = ("cup", "fork", "stack", "cut", "insert", "push", "pan", "hammer")
TABLE1 = {
    "flowcontrol": dict(zip(TASKS, (40, 24, 13, 5, 6, 13, 12, 18))),
    "sift": dict(zip(TASKS, (8, 0, 0, 0, 0, 0, 0, 3))),
    # Behavioural cloning on 20 demos (method=bc method.demos=20, srlab/methods/bc.py); the
    # paper gives no number for BC-1 (every baseline fails with one demo, the text says).
    "bc_20": dict(zip(TASKS, (30, 25, 12, 7, 8, 25, 28, 42))),
    # Relay Imitation Learning on 1 and 20 demos (method=ril, srlab/methods/ril.py).
    "ril_1": dict(zip(TASKS, (0, 0, 0, 0, 0, 3, 2, 2))),
    "ril_20": dict(zip(TASKS, (60, 52, 38, 17, 18, 37, 48, 52))),
    # Latent Motor Plans on 1 and 20 demos (method=lmp, srlab/methods/lmp.py).
    "lmp_1": dict(zip(TASKS, (3, 0, 0, 0, 0, 0, 0, 0))),
    "lmp_20": dict(zip(TASKS, (62, 48, 38, 23, 20, 33, 50, 53))),
    # DDPG from one demonstration and about 30 minutes of supervised exploration
    # (method=ddpgfd, srlab/methods/ddpgfd.py): the paper's own DDPGfD row (SPEC.md's joint
    # "LMP-1 / RIL-1 / DDPGfD" row is the three rows' maximum).
    "ddpgfd": dict(zip(TASKS, (3, 0, 0, 0, 0, 0, 0, 7))),
    "self_replay_random": {"cup": 83, "fork": 63, "stack": 58, "cut": 57, "insert": 77, "push": 63,
               "pan": 62, "hammer": 62},
    "self_replay_active": {"cup": 88, "fork": 83, "stack": 73, "cut": 73, "insert": 73, "push": 77,
               "pan": 73, "hammer": 73},
}
# Table 1's stack has all 4 stages; the stages experiment (its own test set of 10
# configurations) stops it after 1 (grasp A) or 2 (A on the pad). Where Table 1 has the method,
# its number stands for the full task (Self-Replay's 4-stage 80 there is not used); RIL-10 and
# RIL-30 are only in the stages experiment. The paper gives no Random number for it.
STACK_STAGES = {"self_replay_active": {1: 100, 2: 90},
                "ril_10": {1: 60, 2: 40, 4: 15}, "ril_30": {1: 90, 2: 75, 4: 35}}
STACK_STAGES_DEFAULT = 4


def paper_success(method: str, task: str, stages: int | None = None) -> float | None:
    """The paper's success rate (0..1) for a method and task, if it has one: Table 1, or for
    stack with fewer than its 4 stages, or a method only there (RIL-10, RIL-30), the stages
    experiment."""
    value = TABLE1.get(method, {}).get(task)
    if task == "stack" and (value is None or stages not in (None, STACK_STAGES_DEFAULT)):
        value = STACK_STAGES.get(method, {}).get(stages or STACK_STAGES_DEFAULT)
    return None if value is None else value / 100
