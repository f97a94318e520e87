"""Test-time perturbations, each an ``eval`` config key, for the evaluation of every method.

- ``eval.distractors``: that many extra objects, with shapes, sizes and colours that no task
  uses, placed at random around the task's objects without touching them. They exist only in
  the evaluation's scene: no demo or collection ever sees them.
- ``eval.lighting.moved``: the key light comes from another direction with another brightness,
  and the headlight is dimmed.
- ``eval.disturbance``: once per episode, right after a stage completes, undo it: every object
  the stage moved goes back (a held object is dropped at a random free spot, a placed object is
  put back where it was before the stage, or at a random free spot if it was in the gripper
  then). Only stage recognition can recover.
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from dataclasses import dataclass

import mujoco
import numpy as np

from srlab.seeding import DISTRACTORS, DISTURBANCE, eval_rng, generator
from srlab.sim.geometry import wrap_angle

DISTRACTOR_PREFIX = "distractor_"


@dataclass(frozen=True)
class DistractorShape:
    geom: str  # MuJoCo geom type name
    size: tuple[float, float, float]
    rest_z: float  # body origin height when it stands on the table
    radius: float  # footprint bound (m)
    mass: float


# Shapes and sizes no task uses: a ball, a standing capsule, a flat ellipsoid, a coaster, a
# domino and a bottle.
DISTRACTOR_SHAPES = (
    DistractorShape("sphere", (0.018, 0, 0), 0.018, 0.018, 0.04),
    DistractorShape("capsule", (0.011, 0.022, 0), 0.033, 0.011, 0.03),
    DistractorShape("ellipsoid", (0.032, 0.018, 0.013), 0.013, 0.032, 0.04),
    DistractorShape("cylinder", (0.032, 0.004, 0), 0.004, 0.032, 0.03),
    DistractorShape("box", (0.034, 0.011, 0.007), 0.007, 0.036, 0.03),
    DistractorShape("cylinder", (0.013, 0.035, 0), 0.035, 0.013, 0.06),
)
# Colours far from every task's (tests/test_perturb.py checks it): magenta, cyan, yellow,
# mint, purple, pink.
DISTRACTOR_COLOURS = (
    (0.85, 0.15, 0.8), (0.1, 0.85, 0.9), (0.95, 0.9, 0.1),
    (0.55, 1.0, 0.75), (0.45, 0.2, 0.75), (1.0, 0.65, 0.75),
)


def distractor_shapes(count: int, rng: np.random.Generator) -> list[DistractorShape]:
    """``count`` shapes drawn from the set (all different while there are enough)."""
    order = list(rng.permutation(len(DISTRACTOR_SHAPES)))
    while len(order) < count:
        order += list(rng.permutation(len(DISTRACTOR_SHAPES)))
    return [DISTRACTOR_SHAPES[k] for k in order[:count]]


def add_distractors(spec: mujoco.MjSpec, shapes: list[DistractorShape]) -> None:
    """Add one free body per shape to ``spec``, parked in a row off the workspace."""
    for i, shape in enumerate(shapes):
        body = spec.worldbody.add_body(name=f"{DISTRACTOR_PREFIX}{i}",
                                       pos=[0.6, -0.5 + 0.08 * i, shape.rest_z])
        body.add_freejoint(name=f"{DISTRACTOR_PREFIX}{i}")
        body.add_geom(name=f"{DISTRACTOR_PREFIX}{i}",
                      type=getattr(mujoco.mjtGeom, f"mjGEOM_{shape.geom.upper()}"),
                      size=list(shape.size), mass=shape.mass, rgba=[*DISTRACTOR_COLOURS[0], 1],
                      condim=4, friction=[1.0, 0.005, 0.0001])


def place_distractors(task, shapes: list[DistractorShape], placement: dict[str, np.ndarray],
                      rng: np.random.Generator, margin: float = 0.05,
                      gap: float = 0.02) -> dict[str, np.ndarray]:
    """Poses for the distractors around ``placement`` (the task's objects), none touching.

    Drawn in the task's placement area grown by ``margin`` on each side, each at least ``gap``
    from every task object's footprint and from the other distractors.
    """
    p = task.cfg.placement
    center, half = np.asarray(p.center, float), np.asarray(p.size, float) / 2 + margin
    occupied = [(np.asarray(placement[o.body][:2]), o.radius) for o in task.objects]
    poses = {}
    for i, shape in enumerate(shapes):
        for _ in range(p.max_tries):
            xy = rng.uniform(center - half, center + half)
            if all(np.linalg.norm(xy - c) >= r + shape.radius + gap for c, r in occupied):
                break
        else:
            raise RuntimeError(f"eval.distractors: no free spot for distractor {i} of {len(shapes)}")
        occupied.append((xy, shape.radius))
        poses[f"{DISTRACTOR_PREFIX}{i}"] = np.array([*xy, shape.rest_z, rng.uniform(-math.pi, math.pi)])
    return poses


def colour_distractors(model: mujoco.MjModel, count: int, rng: np.random.Generator) -> None:
    """Give each distractor a colour from the set, drawn per episode."""
    for i in range(count):
        rgb = DISTRACTOR_COLOURS[int(rng.integers(len(DISTRACTOR_COLOURS)))]
        model.geom(f"{DISTRACTOR_PREFIX}{i}").rgba[:] = [*rgb, 1.0]


def move_lighting(model: mujoco.MjModel, azimuth_deg: float, elevation_deg: float,
                  brightness: float, headlight: float) -> None:
    """Turn every light to come from ``azimuth_deg`` (about z, from +x) and ``elevation_deg``
    above the table, scale its diffuse by ``brightness`` and the headlight by ``headlight``."""
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    towards_light = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    for i in range(model.nlight):
        model.light_dir[i] = -towards_light
        model.light_pos[i] = 1.2 * towards_light
        model.light_diffuse[i] *= brightness
    model.vis.headlight.diffuse[:] = np.asarray(model.vis.headlight.diffuse) * headlight
    model.vis.headlight.ambient[:] = np.asarray(model.vis.headlight.ambient) * headlight


@contextmanager
def lighting(model: mujoco.MjModel, azimuth_deg: float, elevation_deg: float, brightness: float,
             headlight: float):
    """:func:`move_lighting` for the body of a ``with`` block, the model's own lights again
    after it."""
    changed = (model.light_dir, model.light_pos, model.light_diffuse,
               model.vis.headlight.diffuse, model.vis.headlight.ambient)
    saved = [np.array(a) for a in changed]
    move_lighting(model, azimuth_deg, elevation_deg, brightness, headlight)
    try:
        yield
    finally:
        for target, value in zip(changed, saved):
            target[:] = value


def random_light(rng: np.random.Generator, elevation_deg, brightness, headlight) -> dict:
    """:func:`lighting`'s arguments for a key light from any azimuth, the other three uniform in
    their ``[low, high]``."""
    return {"azimuth_deg": float(rng.uniform(0, 360)),
            "elevation_deg": float(rng.uniform(*elevation_deg)),
            "brightness": float(rng.uniform(*brightness)),
            "headlight": float(rng.uniform(*headlight))}


def free_spot(task, robot, body: str, rng: np.random.Generator, keep_clear: list[tuple],
              gap: float = 0.02, gripper_clearance: float = 0.05,
              clear_height: float = 0.10) -> np.ndarray:
    """A resting pose for ``body`` in the placement area (grown by 5 cm if it is full), clear
    of ``keep_clear`` ((xy, r) pairs) and, unless the fingertips are above ``clear_height``,
    of the gripper's footprint."""
    p = task.cfg.placement
    obj = next(o for o in task.objects if o.body == body)
    center, half = np.asarray(p.center, float), np.asarray(p.size, float) / 2
    tcp = robot.pose()
    mind_gripper = tcp[2] - 0.01 < clear_height
    half_yaw = math.radians(p.yaw_range_deg) / 2
    for grow in (0.0, 0.05):
        for _ in range(p.max_tries):
            xy = rng.uniform(center - half - grow, center + half + grow)
            if mind_gripper and np.linalg.norm(xy - tcp[:2]) < obj.radius + gripper_clearance:
                continue
            if all(np.linalg.norm(xy - c) >= r + obj.radius + gap for c, r in keep_clear):
                return np.array([*xy, obj.rest_z, rng.uniform(-half_yaw, half_yaw)])
    raise RuntimeError(f"eval.disturbance: no free spot to put '{body}'")


class Disturbance:
    """Undo one completed stage per episode (see the module doc).

    The stage is drawn per episode among all but the last (whose completion ends the episode).
    """

    def __init__(self, task, robot, rng: np.random.Generator, extra_footprints=()):
        self.task, self.robot, self.rng = task, robot, rng
        self.extra = list(extra_footprints)  # (xy, radius) of distractors
        self.after_stage = int(rng.integers(task.num_stages - 1)) if task.num_stages > 1 else None
        self.applied: dict | None = None
        self._before: dict[str, np.ndarray] = {}

    def stage_starts(self, stage: int) -> None:
        """Called when stage ``stage``'s interaction is about to be replayed."""
        if self.applied is None and stage == self.after_stage:
            self._before = {o.body: self.robot.body_pose(o.body) for o in self.task.objects}

    def stage_ended(self, stage: int) -> dict | None:
        """Called after the replay; undoes the stage if it is the drawn one and completed."""
        if (self.applied is not None or stage != self.after_stage or not self._before
                or self.task.progress(self.robot) <= stage):
            return None
        robot, moved = self.robot, []
        for o in self.task.objects:
            before, now = self._before[o.body], robot.body_pose(o.body)
            if (np.linalg.norm(now[:3] - before[:3]) > 0.01
                    or abs(wrap_angle(now[3] - before[3])) > math.radians(5)):
                moved.append(o)
        others = [(robot.body_pose(o.body)[:2], o.radius) for o in self.task.objects
                  if o not in moved] + self.extra
        undone = {}
        for o in moved:
            before = self._before[o.body]
            held = robot.touching_gripper(o.body)
            put_back = abs(before[2] - o.rest_z) < 0.005 and not held
            pose = before if put_back else free_spot(self.task, robot, o.body, self.rng, others)
            others.append((pose[:2], o.radius))
            undone[o.body] = pose
        robot.open_gripper()
        for body, pose in undone.items():
            robot.set_body_pose(body, pose)
        robot.forward()
        self.applied = {"after_stage": stage, "step": robot.steps,
                        "objects": {b: [round(float(v), 4) for v in p] for b, p in undone.items()},
                        "progress_after": self.task.progress(robot)}
        return self.applied


class Perturbations:
    """The ``eval`` config's perturbations for one evaluation. The robot must have been made
    with :meth:`shapes_for` as its distractors (see :func:`srlab.app.eval_robot`)."""

    def __init__(self, cfg, task, robot):
        """``cfg``: the run's :class:`srlab.config.EvalConfig`."""
        self.cfg, self.task, self.robot = cfg, task, robot
        self.shapes = self.shapes_for(cfg)
        if cfg.lighting.moved:
            light = cfg.lighting
            move_lighting(robot.model, light.azimuth_deg, light.elevation_deg, light.brightness,
                          light.headlight)

    @staticmethod
    def shapes_for(cfg) -> list[DistractorShape]:
        return distractor_shapes(cfg.distractors, generator(cfg.seed, DISTRACTORS, 0))

    def placement(self, episode: int) -> dict[str, np.ndarray]:
        """Test configuration ``episode``: the task's objects (drawn exactly as without
        perturbations) plus the distractors, drawn from their own stream."""
        placement = self.task.sample_placement(eval_rng(self.cfg.seed, episode))
        if self.shapes:
            rng = generator(self.cfg.seed, DISTRACTORS, episode + 1)
            placement.update(place_distractors(self.task, self.shapes, placement, rng))
            colour_distractors(self.robot.model, len(self.shapes), rng)
        return placement

    def disturbance(self, episode: int, placement: dict[str, np.ndarray]) -> Disturbance | None:
        if not self.cfg.disturbance:
            return None
        extra = [(placement[f"{DISTRACTOR_PREFIX}{i}"][:2], s.radius)
                 for i, s in enumerate(self.shapes)]
        return Disturbance(self.task, self.robot, generator(self.cfg.seed, DISTURBANCE, episode),
                           extra)
