"""Pictures of every task: the overview camera beside the wrist view at the first bottleneck.

    python -m srlab.tools.pictures [--out docs/img] [--tasks cup fork] [--perturbations] [overrides...]

Writes ``<out>/<task>.png`` for each task of ``conf/task`` (or of ``--tasks``); with
``--perturbations`` also ``<out>/perturbations_<task>.png`` (overview with distractors; wrist
view as in training, with distractors, under moved lighting) and ``<out>/disturbance_<task>.png``
(overview right after stage 0 completes, and right after the disturbance undid it).
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import imageio.v3 as iio
import numpy as np

from srlab.config import compose_config, group_options, validate
from srlab.evaluation.video import side_by_side, upscale
from srlab.seeding import demo_rng
from srlab.sim.build import make_robot, make_task
from srlab.sim.geometry import compose

HEIGHT = 240


def task_picture(cfg) -> np.ndarray:
    """(H, W, 3) uint8: overview at the start, wrist view at the start and at bottleneck 0."""
    task = make_task(cfg.task)
    robot = make_robot(cfg.robot, task)
    robot.reset(task.sample_placement(demo_rng(cfg.seed)))
    overview = robot.render(height=HEIGHT, width=HEIGHT * 4 // 3)
    wrist_start = upscale(robot.observe(), HEIGHT)
    stage = task.stages[0]
    robot.move_to(compose(robot.body_pose(stage.reference), stage.bottleneck_offset))
    wrist_bottleneck = upscale(robot.observe(), HEIGHT)
    robot.close()
    return side_by_side(overview, wrist_start, wrist_bottleneck)


def perturbation_pictures(cfg) -> tuple[np.ndarray, np.ndarray]:
    """(perturbations, disturbance) pictures for test configuration 0 of ``cfg.eval.seed``."""
    from srlab.demonstration.operator import ScriptedOperator
    from srlab.sim.perturb import Disturbance, Perturbations

    task = make_task(cfg.task)
    plain = make_robot(cfg.robot, task)
    e = cfg.eval
    shaken = replace(e, distractors=e.distractors or 4)
    robot = make_robot(cfg.robot, task, distractors=Perturbations.shapes_for(shaken))
    placement = Perturbations(shaken, task, robot).placement(0)
    robot.reset(placement)
    plain.reset({o.body: placement[o.body] for o in task.objects})
    overview = robot.render(height=HEIGHT, width=HEIGHT * 4 // 3)
    wrist_plain, wrist_distractors = plain.observe(), robot.observe()
    lit = make_robot(cfg.robot, task)
    Perturbations(replace(e, lighting=replace(e.lighting, moved=True)), task, lit)
    lit.reset({o.body: placement[o.body] for o in task.objects})
    wrist_lit = lit.observe()
    perturbations = side_by_side(overview, *(upscale(w, HEIGHT) for w in
                                             (wrist_plain, wrist_distractors, wrist_lit)))
    # The disturbance, shown with the operator's own stage 0 in the demo configuration.
    demo = ScriptedOperator(task, plain).demonstrate(task.sample_placement(demo_rng(cfg.seed)))
    plain.reset(demo.placement)
    disturbance = Disturbance(task, plain, np.random.default_rng(0))
    disturbance.after_stage = 0
    plain.move_to(demo.true_bottleneck(plain, 0))
    disturbance.stage_starts(0)
    for action in demo.interaction_actions[0]:
        plain.step(action)
    before = plain.render(height=HEIGHT, width=HEIGHT * 4 // 3)
    disturbance.stage_ended(0)
    after = plain.render(height=HEIGHT, width=HEIGHT * 4 // 3)
    for r in (plain, robot, lit):
        r.close()
    return perturbations, side_by_side(before, after)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/img"))
    parser.add_argument("--tasks", nargs="+", default=None)
    parser.add_argument("--perturbations", action="store_true")
    parser.add_argument("overrides", nargs="*")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for name in args.tasks or group_options("task"):
        cfg = validate(compose_config([f"task={name}", *args.overrides]))
        path = args.out / f"{name}.png"
        iio.imwrite(path, task_picture(cfg))
        print(path)
        if args.perturbations:
            perturbations, disturbance = perturbation_pictures(cfg)
            for kind, image in (("perturbations", perturbations), ("disturbance", disturbance)):
                path = args.out / f"{kind}_{name}.png"
                iio.imwrite(path, image)
                print(path)


if __name__ == "__main__":
    main()
