"""The task API: objects placed at random, stages, a success predicate, the operator's script.

A task owns its scene folder ``tasks/<name>/`` (``scene.xml`` plus the task's Python). It
declares which free bodies are placed at random and, per stage, the operator's choices: the
bottleneck as an offset in a reference object's frame, and the interaction as a few gripper-frame
motion segments that the operator turns into per-step actions.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from srlab.config import TASKS_DIR, TaskConfig
from srlab.sim.geometry import wrap_angle


class PlacementError(RuntimeError):
    """No non-overlapping placement was found."""


@dataclass(frozen=True)
class PlacedObject:
    """A free body placed at random. ``radius`` (m) bounds its footprint for the overlap test."""

    body: str
    radius: float
    rest_z: float  # height (m) of the body origin when it stands on the table


@dataclass(frozen=True)
class Move:
    """Operator segment: move by ``delta`` (dx, dy, dz, dyaw), gripper frame, at ``speed`` m/s."""

    delta: tuple[float, float, float, float]
    speed: float = 0.05


@dataclass(frozen=True)
class Grip:
    """Operator segment: close (or open) the gripper and hold still for ``duration`` s."""

    close: bool
    duration: float = 0.6


Segment = Move | Grip


@dataclass(frozen=True)
class Stage:
    """One reach-then-interact stage.

    ``reference``: body whose frame holds the bottleneck; ``bottleneck_offset`` (4,) is the
    operator's bottleneck in that frame; ``interaction`` the operator's segments from there.
    """

    name: str
    reference: str
    bottleneck_offset: tuple[float, float, float, float]
    interaction: tuple[Segment, ...]


def grasp_and_lift(name: str, reference: str, bottleneck_offset, descend: float, lift: float,
                   descend_speed: float = Move.speed, grip_duration: float = Grip.duration,
                   lift_speed: float = Move.speed) -> Stage:
    """The common first half of a pick-and-place: from the bottleneck (``bottleneck_offset`` in
    ``reference``'s frame) go straight down by ``descend`` (m), close the fingers, lift by
    ``lift`` (m)."""
    return Stage(name, reference, bottleneck_offset, (
        Move((0, 0, -descend, 0), speed=descend_speed),
        Grip(close=True, duration=grip_duration),
        Move((0, 0, lift, 0), speed=lift_speed),
    ))


def place_and_release(name: str, reference: str, bottleneck_offset, descend: float,
                      rise: float, descend_speed: float = 0.03, release_duration: float = 0.5,
                      rise_speed: float = Move.speed) -> Stage:
    """The common second half: from the bottleneck above the support go down by ``descend``
    (m), slowly, open the fingers and rise by ``rise`` (m) clear of what was placed."""
    return Stage(name, reference, bottleneck_offset, (
        Move((0, 0, -descend, 0), speed=descend_speed),
        Grip(close=False, duration=release_duration),
        Move((0, 0, rise, 0), speed=rise_speed),
    ))


def segments_to_actions(segments: Sequence[Segment], dt: float, grip: float,
                        max_yaw_rate: float) -> np.ndarray:
    """Per-control-step actions (T, 5), gripper frame, that execute ``segments``.

    ``grip`` is the grip command held before the first segment (1 closed, 0 open).
    """
    rows = []
    for seg in segments:
        if isinstance(seg, Move):
            delta = np.asarray(seg.delta, float)
            duration = max(np.linalg.norm(delta[:3]) / seg.speed, abs(delta[3]) / max_yaw_rate)
            n = max(1, math.ceil(duration / dt - 1e-9))
            velocity = delta / (n * dt)
            rows += [np.append(velocity, grip)] * n
        else:
            grip = 1.0 if seg.close else 0.0
            n = max(1, math.ceil(seg.duration / dt - 1e-9))
            rows += [np.array([0, 0, 0, 0, grip])] * n
    return np.array(rows, dtype=np.float64)


class Task(ABC):
    """Base class of every task. Subclasses set ``objects`` and define ``stages`` and checks.

    ``cfg`` is the task's validated :class:`srlab.config.TaskConfig`.
    """

    objects: tuple[PlacedObject, ...] = ()

    def __init__(self, cfg: TaskConfig):
        self.cfg = cfg
        self.name = cfg.name

    @staticmethod
    def lifted(sim, body: str, origin_height: float, clearance: float = 0.02) -> bool:
        """``body`` is held, its lowest point ``clearance`` (m) above the table; ``origin_height``
        is its origin's height above that point (the object standing: its resting height)."""
        return sim.holding(body) and sim.body_pose(body)[2] - origin_height > clearance

    @property
    def scene_xml(self) -> Path:
        return TASKS_DIR / self.name / "scene.xml"

    @property
    @abstractmethod
    def stages(self) -> tuple[Stage, ...]:
        """The task's stages, in order."""

    @property
    def num_stages(self) -> int:
        return len(self.stages)

    def sample_placement(self, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """Object poses (4,) in the placement area, yaw in the range, footprints apart."""
        p = self.cfg.placement
        center, half = np.asarray(p.center, float), np.asarray(p.size, float) / 2
        half_yaw = math.radians(p.yaw_range_deg) / 2
        for _ in range(p.max_tries):
            xy = rng.uniform(center - half, center + half, size=(len(self.objects), 2))
            yaw = rng.uniform(-half_yaw, half_yaw, size=len(self.objects))
            if self._apart(xy, p.min_gap):
                return {o.body: np.array([x, y, o.rest_z, wrap_angle(t)])
                        for o, (x, y), t in zip(self.objects, xy, yaw)}
        raise PlacementError(
            f"task.placement: no overlap-free placement of {len(self.objects)} objects in "
            f"{p.size} m after {p.max_tries} tries")

    def _apart(self, xy: np.ndarray, gap: float) -> bool:
        for i in range(len(self.objects)):
            for j in range(i + 1, len(self.objects)):
                need = self.objects[i].radius + self.objects[j].radius + gap
                if np.linalg.norm(xy[i] - xy[j]) < need:
                    return False
        return True

    @abstractmethod
    def progress(self, sim) -> int:
        """How many stages the scene shows as done, judged from simulator state alone.

        ``sim`` is the robot backend. A dropped object lowers the count again.
        """

    def success(self, sim) -> bool:
        """The task's success predicate, from simulator state."""
        return self.progress(sim) == self.num_stages


def reversed_actions(actions: np.ndarray) -> np.ndarray:
    """(T, 5) the interaction ``actions`` run backwards: each velocity negated, the grip held
    as it was before that step, so a grasp-and-lift becomes a lower-and-let-go that ends where
    the grasp began."""
    actions = np.asarray(actions, float)
    grips = np.concatenate([[actions[0, 4]], actions[:-1, 4]])
    out = np.empty_like(actions)
    out[:, :4] = -actions[::-1, :4]
    out[:, 4] = grips[::-1]
    return out
