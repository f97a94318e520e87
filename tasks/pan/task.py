"""pan: grasp the pan by its handle and lift it (stage 0); place it flat on the burner (stage 1)."""

from __future__ import annotations

import math

import numpy as np

from srlab.sim.geometry import tilt_from_quat
from srlab.sim.task import PlacedObject, Task, grasp_and_lift, place_and_release

PAN_RADIUS = 0.05
PAN_BASE_HALF = 0.002  # the origin is the base's centre: 2 mm above the table at rest
HANDLE_X = 0.085  # handle centre along the pan's +x (the handle runs from the rim to 12 cm)
GRASP_X = 0.075  # the grasp: 1 cm inside the handle's middle, nearer the centre of mass
HANDLE_Z = 0.015  # handle centre above the pan's origin
BURNER_RADIUS = 0.085
BURNER_HALF = 0.003
APPROACH = 0.05  # bottleneck above the grasp height
PLACE_CLEARANCE = 0.03  # held pan's base above the burner at the place bottleneck
MAX_TILT = math.radians(10)
ON_CENTRE = 0.018  # pan centre to burner centre, horizontally
# Footprint about the pan's centre: the handle's end (12.1 cm) and the open fingers straddling
# it at the grasp (pads 5.6 cm either side, 10 cm out). With the burner's 8.5 cm and the 1 cm
# gap, the two centres must be 21.7 cm apart: about 12% of the uniform draws in the 30 x 20 cm
# area, a few tries of task.placement.max_tries.
PAN_R = 0.122


class PanTask(Task):
    objects = (
        PlacedObject("pan", radius=PAN_R, rest_z=PAN_BASE_HALF),
        PlacedObject("burner", radius=BURNER_RADIUS, rest_z=BURNER_HALF),
    )

    @property
    def stages(self):
        # Gripped there, the TCP is HANDLE_Z above the pan's origin.
        return (
            # TCP 5 cm above the handle, 1 cm inside its middle, fingers across it, the gripper facing
            # the pan (its x along the handle towards the pan; the camera behind, outside).
            grasp_and_lift("grasp_pan", "pan", (GRASP_X, 0.0, HANDLE_Z + APPROACH, math.pi),
                           descend=APPROACH, lift=0.08, descend_speed=0.04, grip_duration=0.8,
                           lift_speed=0.04),
            # The held pan centred over the burner, its handle along the burner's +x (away
            # mark), its base 3 cm above the burner; lower to 2 mm, let go.
            place_and_release(
                "place_on_burner", "burner",
                (GRASP_X, 0.0, BURNER_HALF + PLACE_CLEARANCE + PAN_BASE_HALF + HANDLE_Z, math.pi),
                descend=PLACE_CLEARANCE - 0.002, rise=0.08),
        )

    def progress(self, sim) -> int:
        pan, burner = sim.body_pose("pan"), sim.body_pose("burner")
        level = tilt_from_quat(sim.body_quat("pan")) < MAX_TILT
        on_burner = (level and np.linalg.norm(pan[:2] - burner[:2]) < ON_CENTRE
                     and abs(pan[2] - PAN_BASE_HALF - (burner[2] + BURNER_HALF)) < 0.004
                     and not sim.touching_gripper("pan"))
        if on_burner:
            return 2
        lifted = level and self.lifted(sim, "pan", PAN_BASE_HALF)
        return 1 if lifted else 0
