"""cup: grasp the cup and lift it (stage 0); place it upright on the plate and let go (stage 1)."""

from __future__ import annotations

import numpy as np

from srlab.sim.geometry import tilt_from_quat
from srlab.sim.task import PlacedObject, Task, grasp_and_lift, place_and_release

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
            grasp_and_lift("grasp_cup", "cup", (0.0, 0.0, 0.08, 0.0), descend=0.075, lift=0.10),
            # The held cup's base 3 cm above the plate, centred on it.
            place_and_release("place_on_plate", "plate", (0.0, 0.0, 0.08, 0.0), descend=0.028,
                              rise=0.08),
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
        return 1 if self.lifted(sim, "cup", CUP_HALF_HEIGHT) else 0
