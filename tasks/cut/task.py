"""cut: grasp the knife by its handle and lift it (stage 0); lower the blade down through the
toy vegetable's slot, aligned with it, and hold it there (stage 1).

The slot is 8 mm wide and the blade 2 mm thick (3 mm clearance each side): about 3 mm or 3
degrees off (the yaw error turns the blade about the grasp, 6 cm behind the blade's middle) and
the blade comes down on one of the vegetable's halves instead of into the slot.

The operator grasps the handle with the hand turned half a turn from the knife (its fingers'
front toward the handle's end), so that the blade hangs on the wrist camera's side: at the
cutting bottleneck the camera, 4 cm behind and 5 cm beside the fingers, looks down past the
blade at the whole vegetable. Held the other way (until 2026-12-18) the blade reached 6 cm
ahead of the fingers and the vegetable showed as a sliver at the top of the view, half hidden
by them, so that reaching the slot rested on a few of its edge pixels and a light moved at test
time took most of them away.
"""

from __future__ import annotations

import math

import numpy as np

from srlab.sim.geometry import relative, tilt_from_quat, wrap_angle
from srlab.sim.task import Grip, Move, PlacedObject, Stage, Task, grasp_and_lift

# Knife frame (origin mid-length, on the table; +x toward the blade tip).
GRASP_X = -0.023  # handle point above the centre of mass, where the fingers close
GRASP_Z = 0.034  # TCP height at the grasp: pads 4 mm above the foot, on the handle
BLADE_CENTER_X = 0.04  # middle of the blade's length
BLADE_EDGE_Z = 0.008  # edge height above the knife's base plane
# Vegetable frame (origin at the centre of its bottom; the slot runs along x).
VEG_TOP = 0.036
SLOT_FLOOR = 0.006
SLOT_HALF_WIDTH = 0.004
APPROACH = 0.025  # blade edge above the vegetable's top at the cutting bottleneck
CUT_EDGE_Z = 0.014  # where the operator stops the edge: 22 mm into the 30 mm slot
SUCCESS_EDGE_Z = 0.022  # the edge must be at least 14 mm into the slot


class CutTask(Task):
    objects = (
        PlacedObject("knife", radius=0.08, rest_z=0.0),
        PlacedObject("vegetable", radius=0.035, rest_z=0.0),
    )

    @property
    def stages(self):
        tcp_over_edge = GRASP_Z - BLADE_EDGE_Z
        return (
            # TCP 4 cm above the grasp point, fingers across the handle, the hand turned half
            # a turn from the knife (the blade on the camera's side).
            grasp_and_lift("grasp_knife", "knife", (GRASP_X, 0.0, GRASP_Z + 0.04, math.pi),
                           descend=0.04, lift=0.08),
            # The blade's edge 2.5 cm above the vegetable, its middle over the slot's middle,
            # the knife along the slot (turned half a turn from the vegetable, the hand not);
            # lower it through the slot and hold it there.
            Stage("cut_vegetable", "vegetable",
                  (BLADE_CENTER_X - GRASP_X, 0.0, VEG_TOP + APPROACH + tcp_over_edge, 0.0), (
                      Move((0, 0, -(VEG_TOP + APPROACH - CUT_EDGE_Z), 0), speed=0.03),
                      Grip(close=True, duration=0.4),
                  )),
        )

    def blade_in_slot(self, sim) -> bool:
        """The knife upright, along the slot, its blade's middle between the halves, the edge
        below SUCCESS_EDGE_Z in the vegetable's frame."""
        knife, veg = sim.body_pose("knife"), sim.body_pose("vegetable")
        if (tilt_from_quat(sim.body_quat("knife")) > math.radians(8)
                or tilt_from_quat(sim.body_quat("vegetable")) > math.radians(8)):
            return False
        # Align mod pi: the slot has no direction.
        dyaw = wrap_angle(knife[3] - veg[3])
        if min(abs(dyaw), math.pi - abs(dyaw)) > math.radians(6):
            return False
        mid = knife.copy()
        mid[:2] += BLADE_CENTER_X * np.array([math.cos(knife[3]), math.sin(knife[3])])
        local = relative(veg, mid)
        edge_z = local[2] + BLADE_EDGE_Z
        return (abs(local[0]) < 0.015 and abs(local[1]) < SLOT_HALF_WIDTH
                and edge_z < SUCCESS_EDGE_Z)

    def progress(self, sim) -> int:
        held = sim.holding("knife")
        if held and self.blade_in_slot(sim):
            return 2
        # Held with its foot off the table (a blade stuck on the vegetable still counts).
        return 1 if self.lifted(sim, "knife", 0.0, clearance=0.005) else 0
