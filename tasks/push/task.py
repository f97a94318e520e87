"""push: push block 1 into its goal zone (stage 0), then block 2 into its zone (stage 1).

Each zone is painted a fixed distance in front of its block (``ZONE_AHEAD`` along the block's
+x), so the one demonstrated push, replayed from a bottleneck fixed in the block's frame, solves
every configuration: :meth:`PushTask.sample_placement` places the two (block, zone) units.
"""

from __future__ import annotations

import math

import numpy as np

from srlab.sim.geometry import compose, relative, rotate_xy, tilt_from_quat, wrap_angle
from srlab.sim.task import Grip, Move, PlacedObject, PlacementError, Stage, Task

BLOCK_HALF = (0.02, 0.03, 0.015)  # x (push direction), y, z
ZONE_HALF = (0.032, 0.042)  # 1.2 cm larger than the block on every side
ZONE_REST = 0.0005
ZONE_AHEAD = 0.09  # zone centre in front of the block centre, block frame +x
PAD_HALF_X = 0.008  # finger pad half length along the gripper's x
APPROACH_GAP = 0.025  # pads to the block's back face at the bottleneck
# TCP at the bottleneck: behind the block, pads' lower ends 1.5 cm above its top.
BOTTLENECK = (-(BLOCK_HALF[0] + PAD_HALF_X + APPROACH_GAP), 0.0, 0.055, 0.0)
PUSH_Z = 0.02  # TCP height while pushing: pads from 1 cm up, across the lower 2 cm of the face
MAX_YAW_ERROR = math.radians(10)
# Footprints (m) for the overlap test: block and zone circumscribed discs, and the closed
# pads' disc at the push start, behind the block.
BLOCK_R = math.hypot(*BLOCK_HALF[:2])
ZONE_R = math.hypot(*ZONE_HALF)
PUSHER_R = 0.025
# The pusher rises this high (TCP, m above the table) after each push, as an operator lifts a
# tool clear: from there the wrist camera sees the whole placement area, so the next block is
# in view wherever it stands (at 0.08 it was out of view in 6 of 20 test scenes).
LIFT_Z = 0.18


def _push(name: str, block: str) -> Stage:
    return Stage(name, block, BOTTLENECK, (
        Grip(close=True, duration=0.4),
        Move((0, 0, PUSH_Z - BOTTLENECK[2], 0), speed=0.05),
        # Close the gap, then push the block by exactly the zone's distance.
        Move((APPROACH_GAP + ZONE_AHEAD, 0, 0, 0), speed=0.04),
        Move((-0.02, 0, 0, 0), speed=0.04),
        Move((0, 0, LIFT_Z - PUSH_Z, 0), speed=0.08),
    ))


class PushTask(Task):
    objects = (
        PlacedObject("block_1", radius=BLOCK_R, rest_z=BLOCK_HALF[2]),
        PlacedObject("block_2", radius=BLOCK_R, rest_z=BLOCK_HALF[2]),
        PlacedObject("zone_1", radius=ZONE_R, rest_z=ZONE_REST),
        PlacedObject("zone_2", radius=ZONE_R, rest_z=ZONE_REST),
    )
    units = (("block_1", "zone_1"), ("block_2", "zone_2"))

    @property
    def stages(self):
        return (_push("push_block_1", "block_1"), _push("push_block_2", "block_2"))

    def sample_placement(self, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """Each block uniform in the area with yaw in the range, its zone ``ZONE_AHEAD`` in
        front; redrawn until both zones are in the area too and the units' footprints (block,
        zone and the pusher's start behind the block) are apart."""
        p = self.cfg.placement
        center, half = np.asarray(p.center, float), np.asarray(p.size, float) / 2
        half_yaw = math.radians(p.yaw_range_deg) / 2
        discs = ((0.0, BLOCK_R), (ZONE_AHEAD, ZONE_R), (BOTTLENECK[0], PUSHER_R))
        for _ in range(p.max_tries):
            xy = rng.uniform(center - half, center + half, size=(len(self.units), 2))
            yaw = rng.uniform(-half_yaw, half_yaw, size=len(self.units))
            blocks = [np.array([x, y, BLOCK_HALF[2], t]) for (x, y), t in zip(xy, yaw)]
            zones = [compose(b, (ZONE_AHEAD, 0, ZONE_REST - BLOCK_HALF[2], 0)) for b in blocks]
            if any(np.any(np.abs(z[:2] - center) > half) for z in zones):
                continue
            footprints = [[(b[:2] + rotate_xy(np.array([dx, 0.0]), b[3]), r) for dx, r in discs]
                          for b in blocks]
            if all(np.linalg.norm(c1 - c2) >= r1 + r2 + p.min_gap
                   for i in range(len(blocks)) for j in range(i + 1, len(blocks))
                   for c1, r1 in footprints[i] for c2, r2 in footprints[j]):
                out = {}
                for (block, zone), b, z in zip(self.units, blocks, zones):
                    b[3], z[3] = wrap_angle(b[3]), wrap_angle(z[3])
                    out[block], out[zone] = b, z
                return out
        raise PlacementError(
            f"task.placement: no overlap-free placement of the push units in {p.size} m after "
            f"{p.max_tries} tries")

    def in_zone(self, sim, block: str, zone: str) -> bool:
        """The whole block inside its zone, flat on the table, aligned, gripper clear."""
        local = relative(sim.body_pose(zone), sim.body_pose(block))
        hx, hy = BLOCK_HALF[:2]
        corners = rotate_xy(np.array([[hx, hy], [hx, -hy], [-hx, hy], [-hx, -hy]]), local[3])
        corners += local[:2]
        return (bool(np.all(np.abs(corners[:, 0]) <= ZONE_HALF[0]))
                and bool(np.all(np.abs(corners[:, 1]) <= ZONE_HALF[1]))
                and abs(float(wrap_angle(local[3]))) < MAX_YAW_ERROR
                and tilt_from_quat(sim.body_quat(block)) < math.radians(5)
                and abs(sim.body_pose(block)[2] - BLOCK_HALF[2]) < 0.003
                and not sim.touching_gripper(block))

    def progress(self, sim) -> int:
        if not self.in_zone(sim, "block_1", "zone_1"):
            return 0
        return 2 if self.in_zone(sim, "block_2", "zone_2") else 1
