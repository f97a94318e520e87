"""cup: grasp the cup and lift it (stage 0); place it upright on the plate and let go (stage 1)."""

from __future__ import annotations

import numpy as np

from srlab.sim.geometry import tilt_from_quat
from srlab.sim.task import Grip, Move, PlacedObject, Stage, Task

CUP_HALF_HEIGHT = 0.04
CUP_RADIUS = 0.025
PLATE_RADIUS = 0.08
PLATE_TOP = 0.012


class CupTask(Task):
    objects = (
        PlacedObject("cup", radius=0.042, rest_z=CUP_HALF_HEIGHT),
        PlacedObject("plate", radius=PLATE_RADIUS, rest_z=PLATE_TOP / 2),
    )

    @property
    def stages(self):
        return (
            # TCP 4 cm above the rim, fingers across the cup, the handle pointing forward.
            Stage("grasp_cup", "cup", (0.0, 0.0, 0.08, 0.0), (
                Move((0, 0, -0.075, 0)),
                Grip(close=True),
                Move((0, 0, 0.10, 0)),
            )),
            # The held cup's base 3 cm above the plate, centred on it.
            Stage("place_on_plate", "plate", (0.0, 0.0, 0.08, 0.0), (
                Move((0, 0, -0.028, 0), speed=0.03),
                Grip(close=False, duration=0.5),
                Move((0, 0, 0.08, 0)),
            )),
        )

    def progress(self, sim) -> int:
        cup, plate = sim.body_pose("cup"), sim.body_pose("plate")
        upright = tilt_from_quat(sim.body_quat("cup")) < np.radians(10)
        base = cup[2] - CUP_HALF_HEIGHT
        on_plate = (upright and np.linalg.norm(cup[:2] - plate[:2]) < PLATE_RADIUS - CUP_RADIUS
                    and abs(base - (plate[2] + PLATE_TOP / 2)) < 0.006
                    and not sim.touching_gripper("cup"))
        if on_plate:
            return 2
        lifted = sim.holding("cup") and base > 0.02
        return 1 if lifted else 0
