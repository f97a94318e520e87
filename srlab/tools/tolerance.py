"""How precise must reaching be? Success of the oracle against an injected bottleneck error.

    python -m srlab.tools.tolerance task=cup eval.episodes=20

Every stage's true bottleneck is offset by a position error (random horizontal direction) or a
yaw error (random sign) before the demo's interaction is replayed. Prints a markdown table.
"""

from __future__ import annotations

import math
import sys

from srlab.config import compose_config, validate
from srlab.demonstration.operator import ScriptedOperator
from srlab.demonstration.oracle import run_oracle
from srlab.evaluation.results import summarize
from srlab.seeding import demo_rng
from srlab.sim.build import make_robot, make_task

POSITION_ERRORS_MM = (0, 2, 5, 10, 15, 20, 30)
YAW_ERRORS_DEG = (5, 10, 20, 30)


def tolerance_table(cfg) -> list[tuple[float, float, float]]:
    """Rows (position error mm, yaw error deg, success rate)."""
    task = make_task(cfg.task)
    robot = make_robot(cfg.robot, task)
    demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(cfg.seed)))
    rows = [(mm, 0, None) for mm in POSITION_ERRORS_MM] + [(0, deg, None) for deg in YAW_ERRORS_DEG]
    out = []
    for mm, deg, _ in rows:
        records = run_oracle(task, robot, demo, cfg.eval.episodes, cfg.eval.seed,
                             position_error=mm / 1000, yaw_error=math.radians(deg))
        out.append((mm, deg, summarize(records)["success_rate"]))
    robot.close()
    return out


def main(argv: list[str]) -> None:
    cfg = validate(compose_config(argv))
    rows = tolerance_table(cfg)
    print(f"task={cfg.task.name}, {cfg.eval.episodes} test configurations from eval.seed={cfg.eval.seed}")
    print("| position error (mm) | yaw error (deg) | oracle success |")
    print("|---:|---:|---:|")
    for mm, deg, rate in rows:
        print(f"| {mm} | {deg} | {rate:.2f} |")


if __name__ == "__main__":
    main(sys.argv[1:])
