"""insert: grasp the keyed peg near its top and lift it (stage 0); insert it into the matching
hole of the block and let go (stage 1).

The hole leaves 3.5 mm of clearance on every side and the key fits its notch one way only, so
the peg only goes in when it arrives within about 3 mm and 7 degrees of the hole's axis;
otherwise its end lands on the block's top.
"""

from __future__ import annotations

import numpy as np

from srlab.sim.geometry import relative, tilt_from_quat
from srlab.sim.task import PlacedObject, Task, grasp_and_lift, place_and_release

PEG_HALF_HEIGHT = 0.04
# TCP above the peg's centre when it holds it: the pads reach 2 mm below the centre of mass,
# so the hanging peg does not swing in the jaw, and stay 1.2 cm above the block when it is in.
GRASP_ABOVE_ORIGIN = 0.008
BLOCK_HALF_HEIGHT = 0.015
HOLE_FLOOR = -0.011  # block frame
SEATED_Z = HOLE_FLOOR + PEG_HALF_HEIGHT  # the seated peg's centre, block frame
APPROACH = 0.05  # grasp bottleneck: the open fingers' ends 8 mm above the peg's top
ENTRY_GAP = 0.03  # insert bottleneck: the held peg's end this far above the block's top
RELEASE_GAP = 0.001  # the peg's end above the hole's floor when the jaw opens


class InsertTask(Task):
    objects = (
        PlacedObject("peg", radius=0.045, rest_z=PEG_HALF_HEIGHT),
        PlacedObject("block", radius=0.059, rest_z=BLOCK_HALF_HEIGHT),
    )

    @property
    def stages(self):
        entry_z = BLOCK_HALF_HEIGHT + ENTRY_GAP + PEG_HALF_HEIGHT + GRASP_ABOVE_ORIGIN
        release_z = SEATED_Z + RELEASE_GAP + GRASP_ABOVE_ORIGIN
        return (
            # TCP 5 cm above the grasp, the jaw across the peg, gripper +x through the key.
            grasp_and_lift("grasp_peg", "peg", (0.0, 0.0, GRASP_ABOVE_ORIGIN + APPROACH, 0.0),
                           descend=APPROACH, lift=0.10),
            # The held peg's end 3 cm above the hole, key over the notch; push it straight in.
            place_and_release("insert_peg", "block", (0.0, 0.0, entry_z, 0.0),
                              descend=entry_z - release_z, rise=0.08, descend_speed=0.02),
        )

    def seated(self, sim) -> bool:
        """The peg stands in the hole, down on its floor, let go; the block still flat."""
        local = relative(sim.body_pose("block"), sim.body_pose("peg"))
        return (tilt_from_quat(sim.body_quat("peg")) < np.radians(8)
                and tilt_from_quat(sim.body_quat("block")) < np.radians(4)
                and np.abs(local[:2]).max() < 0.004
                and abs(np.degrees(local[3])) < 12.0
                and abs(local[2] - SEATED_Z) < 0.003
                and not sim.touching_gripper("peg"))

    def progress(self, sim) -> int:
        if self.seated(sim):
            return 2
        return 1 if self.lifted(sim, "peg", PEG_HALF_HEIGHT) else 0
