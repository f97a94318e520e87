"""hammer: grasp the mallet by its handle and lift it (stage 0); strike the button with a quick
downward stroke of the head and come back up (stage 1).

The button stays down once struck (frictionloss on its slide joint), so success is read from
the simulator at the end: the button pressed by at least PRESSED, the hammer still in hand.
"""

from __future__ import annotations

import math

from srlab.sim.geometry import tilt_from_quat
from srlab.sim.task import Move, PlacedObject, Stage, Task, grasp_and_lift

# Hammer frame (origin on the table under the grasp point; +x toward the head).
GRASP_Z = 0.03  # TCP height at the grasp: the handle's mid height
HEAD_X = 0.04  # the head's axis
# Base frame (origin at the centre of its bottom).
BUTTON_TOP = 0.043
APPROACH = 0.03  # head face above the button's top at the strike bottleneck
STROKE_DEPTH = 0.011  # how far the operator's stroke drives the face below the button's top
PRESSED = 0.008  # m of button travel that counts as pressed: a flat face on the rim allows
# 3 mm, a face tipped on the rim edge about 6 mm; a square strike drives it to the 12 mm stop


class HammerTask(Task):
    objects = (
        PlacedObject("hammer", radius=0.11, rest_z=0.0),
        PlacedObject("button_base", radius=0.057, rest_z=0.0),
    )

    @property
    def stages(self):
        return (
            # TCP 4 cm above the handle over the centre of mass, fingers across the handle.
            grasp_and_lift("grasp_hammer", "hammer", (0.0, 0.0, GRASP_Z + 0.04, 0.0), descend=0.04,
                           lift=0.08),
            # The head's face 3 cm above the button, its axis over the button's; strike at the
            # speed limit and come back up.
            Stage("strike_button", "button_base",
                  (-HEAD_X, 0.0, BUTTON_TOP + APPROACH + GRASP_Z, 0.0), (
                      Move((0, 0, -(APPROACH + STROKE_DEPTH), 0), speed=0.1),
                      Move((0, 0, APPROACH + STROKE_DEPTH, 0), speed=0.1),
                  )),
        )

    @staticmethod
    def button_travel(sim) -> float:
        """How far (m) the button has been pushed down into its housing."""
        return -float(sim.data.qpos[sim.model.joint("button").qposadr[0]])

    def progress(self, sim) -> int:
        held = sim.holding("hammer")
        if not held:
            return 0
        base_flat = tilt_from_quat(sim.body_quat("button_base")) < math.radians(10)
        if base_flat and self.button_travel(sim) >= PRESSED:
            return 2
        return 1 if sim.body_pose("hammer")[2] > 0.02 else 0
