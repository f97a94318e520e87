"""fork: grasp the toy fork by its handle and lift it (stage 0); lay it into its holder between
the clamps and let go (stage 1).

The holder's clamps leave 4 mm of clearance across the fork and its end stops 5 mm along it, so
the fork only drops in when it arrives within a few mm and about 5 degrees of the pocket;
otherwise it lands on a wall.
"""

from __future__ import annotations

import numpy as np

from srlab.sim.geometry import relative, tilt_from_quat
from srlab.sim.task import PlacedObject, Task, grasp_and_lift, place_and_release

FORK_HALF_HEIGHT = 0.008  # the handle's; the body origin is at its mid-height
GRASP_ABOVE_ORIGIN = 0.005  # TCP height above the fork's origin when it holds the fork
TRAY_TOP = 0.003  # holder frame
SEATED_Z = TRAY_TOP + FORK_HALF_HEIGHT  # the seated fork's origin, holder frame
APPROACH = 0.045  # the bottleneck is this far above where the interaction starts to matter
RELEASE_GAP = 0.002  # the fork's bottom above the tray when the jaw opens


class ForkTask(Task):
    objects = (
        PlacedObject("fork", radius=0.078, rest_z=FORK_HALF_HEIGHT),
        PlacedObject("holder", radius=0.093, rest_z=TRAY_TOP),
    )

    @property
    def stages(self):
        release_z = SEATED_Z + RELEASE_GAP + GRASP_ABOVE_ORIGIN  # TCP, holder frame
        return (
            # TCP 4.5 cm above the grasp, jaw across the handle, gripper +x along the tines.
            grasp_and_lift("grasp_fork", "fork", (0.0, 0.0, GRASP_ABOVE_ORIGIN + APPROACH, 0.0),
                           descend=APPROACH, lift=0.10),
            # The held fork's bottom 4.5 cm above its seat, square to the pocket.
            place_and_release("into_holder", "holder", (0.0, 0.0, release_z + APPROACH, 0.0),
                              descend=APPROACH, rise=0.08),
        )

    def in_holder(self, sim) -> bool:
        """The fork lies flat in the pocket (on the tray, not on a wall), let go."""
        local = relative(sim.body_pose("holder"), sim.body_pose("fork"))
        return (tilt_from_quat(sim.body_quat("fork")) < np.radians(4)
                and tilt_from_quat(sim.body_quat("holder")) < np.radians(4)
                and abs(local[0]) < 0.006 and abs(local[1]) < 0.005
                and abs(np.degrees(local[3])) < 8.0
                and abs(local[2] - SEATED_Z) < 0.002
                and not sim.touching_gripper("fork"))

    def progress(self, sim) -> int:
        if self.in_holder(sim):
            return 2
        return 1 if self.lifted(sim, "fork", FORK_HALF_HEIGHT) else 0
