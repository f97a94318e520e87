"""The operator's single demonstration and its versioned file format.

A demo file is a deterministic ``.npz`` (:mod:`srlab.npzio`) of arrays plus ``meta.json``: the
same demo gives the same bytes. Shapes (N stages, T demo steps, H x W wrist images):

    bottleneck_poses    (N, 4)  world frame, read from kinematics at the end of each reach
    bottleneck_offsets  (N, 4)  the same poses in their reference object's frame
    bottleneck_images   (N, H, W, 3) uint8
    interaction_{j}     (T_j, 5) gripper-frame actions replayed open-loop
    traj_images (T, H, W, 3), traj_poses (T, 4), traj_actions (T, 5), traj_stages (T,),
    traj_phases (T,)    the whole demo (0 reach, 1 interaction), for baselines that need it
"""

from __future__ import annotations

import hashlib
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from srlab.geometry import compose
from srlab.npzio import read_npz, write_npz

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

    @property
    def num_stages(self) -> int:
        return len(self.references)

    def true_bottleneck(self, robot, stage: int) -> np.ndarray:
        """(4,) ``stage``'s bottleneck in ``robot``'s scene as it is now: the demo's offset
        composed with its reference object's current pose."""
        return compose(robot.body_pose(self.references[stage]), self.bottleneck_offsets[stage])

    def save(self, path: Path) -> str:
        """Write the demo; returns the file's sha256."""
        meta = {
            "format": FORMAT, "version": FORMAT_VERSION, "task": self.task, "seed": self.seed,
            "success": self.success, "references": self.references,
            "placement": {k: [float(x) for x in v] for k, v in self.placement.items()},
        }
        arrays = {
            "bottleneck_poses": self.bottleneck_poses,
            "bottleneck_offsets": self.bottleneck_offsets,
            "bottleneck_images": self.bottleneck_images,
            **{f"interaction_{j}": a for j, a in enumerate(self.interaction_actions)},
            **{f"traj_{k}": v for k, v in self.trajectory.items()},
        }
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
            )
        except KeyError as err:
            raise DemoFileError(f"{path}: demo file lacks {err}") from None


def file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()
