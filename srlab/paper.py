"""The Self-Replay paper's numbers (real robot, success %), to print beside ours."""

TABLE1 = {
    "random": {"cup": 83, "fork": 63, "stack": 58, "cut": 57, "insert": 77, "push": 63,
               "pan": 62, "hammer": 62},
    "active": {"cup": 88, "fork": 83, "stack": 73, "cut": 73, "insert": 73, "push": 77,
               "pan": 73, "hammer": 73},
}


def paper_success(method: str, task: str) -> float | None:
    """The paper's Table 1 success rate (0..1) for a collector and task, if it has one."""
    value = TABLE1.get(method, {}).get(task)
    return None if value is None else value / 100
