"""The operator's single demonstration and its versioned file format.

A demo file is a deterministic ``.npz`` (:mod:`srlab.data.npzio`) of arrays plus ``meta.json``: the
same demo gives the same bytes. Shapes (N stages, T demo steps, H x W wrist images):

    bottleneck_poses    (N, 4)  world frame, read from kinematics at the end of each reach
    bottleneck_offsets  (N, 4)  the same poses in their reference object's frame
    bottleneck_images   (N, H, W, 3) uint8
    interaction_{j}     (T_j, 5) gripper-frame actions replayed open-loop
    traj_images (T, H, W, 3), traj_poses (T, 4), traj_actions (T, 5), traj_stages (T,),
    traj_phases (T,)    the whole demo (0 reach, 1 interaction), for baselines that need it
    held_offsets        (N, 4)  per stage, the object held at the bottleneck (meta ``held``:
                        its body, "" for none) in the reference object's frame there

For a stage entered with an object in the hand, the bottleneck that matters is where that
object must be relative to the reference, not where the gripper was: a test grasp seldom holds
the object exactly as the demo's did (:meth:`Demo.true_bottleneck`).
"""

from __future__ import annotations

import hashlib
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from srlab.data.npzio import read_npz, write_npz
from srlab.sim.geometry import compose, relative

FORMAT = "srlab-demo"
FORMAT_VERSION = 1


class DemoFileError(ValueError):
    """A demo file is missing, corrupt, of another version, or of another task."""


@dataclass
class Demo:
    task: str
    placement: dict[str, np.ndarray]
    references: list[str]
    bottleneck_poses: np.ndarray
    bottleneck_offsets: np.ndarray
    bottleneck_images: np.ndarray
    interaction_actions: list[np.ndarray]
    trajectory: dict[str, np.ndarray] = field(default_factory=dict)
    success: bool = False
    seed: int = 0
    # Per stage: the body held at the bottleneck ("" for none) and its pose in the reference's
    # frame there. None in files written before they were recorded: see reconstruct_held.
    held: list[str] | None = None
    held_offsets: np.ndarray | None = None

    @property
    def num_stages(self) -> int:
        return len(self.references)

    def true_bottleneck(self, robot, stage: int) -> np.ndarray:
        """(4,) ``stage``'s bottleneck in ``robot``'s scene as it is now: the demo's offset
        composed with its reference object's current pose; or, when the stage began with an
        object in the hand and that object is in the hand now, the gripper pose that puts
        the object where the demo had it relative to the reference (the grasp as it is)."""
        reference = robot.body_pose(self.references[stage])
        held = self.held[stage] if self.held is not None else ""
        if held and robot.touching_gripper(held):
            object_goal = compose(reference, self.held_offsets[stage])
            return compose(object_goal, relative(robot.body_pose(held), robot.pose()))
        return compose(reference, self.bottleneck_offsets[stage])

    def save(self, path: Path) -> str:
        """Write the demo; returns the file's sha256."""
        meta = {
            "format": FORMAT, "version": FORMAT_VERSION, "task": self.task, "seed": self.seed,
            "success": self.success, "references": self.references,
            "placement": {k: [float(x) for x in v] for k, v in self.placement.items()},
        }
        if self.held is not None:
            meta["held"] = list(self.held)
        arrays = {
            "bottleneck_poses": self.bottleneck_poses,
            "bottleneck_offsets": self.bottleneck_offsets,
            "bottleneck_images": self.bottleneck_images,
            **{f"interaction_{j}": a for j, a in enumerate(self.interaction_actions)},
            **{f"traj_{k}": v for k, v in self.trajectory.items()},
        }
        if self.held_offsets is not None:
            arrays["held_offsets"] = self.held_offsets
        write_npz(path, arrays, meta)
        return file_sha256(path)

    @classmethod
    def load(cls, path: Path, task: str | None = None, num_stages: int | None = None) -> "Demo":
        """Read a demo file; a corrupt or mismatched one raises :class:`DemoFileError`."""
        path = Path(path)
        if not path.is_file():
            raise DemoFileError(f"{path}: no demo file")
        try:
            arrays, meta = read_npz(path)
            meta = meta or {}
        except (zipfile.BadZipFile, zlib.error, KeyError, ValueError, OSError, EOFError) as err:
            raise DemoFileError(f"{path}: corrupt demo file ({err})") from None
        if meta.get("format") != FORMAT or meta.get("version") != FORMAT_VERSION:
            raise DemoFileError(f"{path}: not an {FORMAT} v{FORMAT_VERSION} file "
                                f"(format={meta.get('format')}, version={meta.get('version')})")
        if task is not None and meta["task"] != task:
            raise DemoFileError(f"{path}: demo of task '{meta['task']}', this run is '{task}'")
        n = len(meta["references"])
        if num_stages is not None and n != num_stages:
            raise DemoFileError(f"{path}: demo has {n} stages, the task has {num_stages}")
        try:
            return cls(
                task=meta["task"], seed=meta["seed"], success=meta["success"],
                references=list(meta["references"]),
                placement={k: np.asarray(v) for k, v in meta["placement"].items()},
                bottleneck_poses=arrays["bottleneck_poses"],
                bottleneck_offsets=arrays["bottleneck_offsets"],
                bottleneck_images=arrays["bottleneck_images"],
                interaction_actions=[arrays[f"interaction_{j}"] for j in range(n)],
                trajectory={k[5:]: v for k, v in arrays.items() if k.startswith("traj_")},
                held=list(meta["held"]) if "held" in meta else None,
                held_offsets=arrays.get("held_offsets"),
            )
        except KeyError as err:
            raise DemoFileError(f"{path}: demo file lacks {err}") from None


def file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def held_at_bottleneck(task, robot, reference: str) -> tuple[str, np.ndarray]:
    """The object in the gripper now (not the reference; "" if none) and its pose in the
    reference's frame: what :class:`Demo` keeps per stage at its bottleneck."""
    for o in task.objects:
        if o.body != reference and robot.touching_gripper(o.body):
            return o.body, relative(robot.body_pose(reference), robot.body_pose(o.body))
    return "", np.zeros(4)


def reconstruct_held(demo: Demo, task, robot) -> None:
    """Fill in ``held`` for a demo file from before it was recorded: the demo replayed in its
    own scene (go to each bottleneck, replay its interaction), as the collector does. Resets
    ``robot``."""
    if demo.held is not None:
        return
    robot.reset(demo.placement)
    held, offsets = [], []
    for j in range(demo.num_stages):
        robot.move_to(demo.bottleneck_poses[j])
        body, offset = held_at_bottleneck(task, robot, demo.references[j])
        held.append(body)
        offsets.append(offset)
        for action in demo.interaction_actions[j]:
            robot.step(action)
    demo.held, demo.held_offsets = held, np.array(offsets)
