"""stack: grasp cube A; place it on the pad; grasp cube B; place it on A.

``task.stages`` picks how much of that sequence is the task: 1 (grasp and lift A), 2 (A on the
pad) or 4 (B on A on the pad).
"""

from __future__ import annotations

import numpy as np

from srlab.sim.geometry import relative, tilt_from_quat
from srlab.sim.task import PlacedObject, Stage, Task, grasp_and_lift, place_and_release

HALF = 0.02  # cube half size
PAD_HALF, PAD_TOP = 0.045, 0.005
PLACE_CLEARANCE = 0.05  # held cube base above its support at the place bottleneck


def _grasp(name: str, cube: str) -> Stage:
    # TCP 4 cm above the cube's top, fingers across two faces; grasp at the cube's centre.
    return grasp_and_lift(name, cube, (0.0, 0.0, 0.06, 0.0), descend=0.06, lift=0.08)


def _place(name: str, support: str, height: float) -> Stage:
    # The held cube's base 5 cm above the support's top, clear of the other cube (4 cm tall)
    # on the way in; lower it to 2 mm and let go.
    return place_and_release(name, support, (0.0, 0.0, height, 0.0),
                             descend=PLACE_CLEARANCE - 0.002, rise=0.06, descend_speed=0.04)


class StackTask(Task):
    objects = (
        PlacedObject("cube_a", radius=0.045, rest_z=HALF),
        PlacedObject("cube_b", radius=0.045, rest_z=HALF),
        PlacedObject("pad", radius=0.064, rest_z=PAD_TOP / 2),
    )

    @property
    def stages(self):
        all_stages = (
            _grasp("grasp_a", "cube_a"),
            _place("place_a_on_pad", "pad", PAD_TOP / 2 + PLACE_CLEARANCE + HALF),
            _grasp("grasp_b", "cube_b"),
            _place("place_b_on_a", "cube_a", HALF + PLACE_CLEARANCE + HALF),
        )
        return all_stages[: self.cfg.stages]

    def _on(self, sim, cube: str, support: str, support_top: float, tol: float) -> bool:
        pose, under = sim.body_pose(cube), sim.body_pose(support)
        local = relative(under, pose)
        return (tilt_from_quat(sim.body_quat(cube)) < np.radians(10)
                and np.abs(local[:2]).max() < tol
                and abs(pose[2] - HALF - (under[2] + support_top)) < 0.006
                and not sim.touching_gripper(cube))

    def progress(self, sim) -> int:
        a_on_pad = self._on(sim, "cube_a", "pad", PAD_TOP / 2, PAD_HALF - 0.01)
        if a_on_pad:
            if self.num_stages > 2 and self._on(sim, "cube_b", "cube_a", HALF, 0.015):
                return 4
            if self.num_stages > 2 and self.lifted(sim, "cube_b", HALF):
                return 3
            return min(2, self.num_stages)
        return 1 if self.lifted(sim, "cube_a", HALF) else 0
