"""The self-collected dataset: one file per trajectory, appended as collection goes.

Layout under ``<run_dir>/dataset/``::

    stage_<j>/traj_<k>.npz   images (T, H, W, 3) uint8, poses (T, 4) world, bottleneck (4,),
                             segments (T, H, W) uint8: the low two bits 0 table, 1 objects
                             the stage is not about, 2 the rest (reference, held object,
                             gripper); the high six the pixel's object group (see
                             :func:`pack_segments`; 0 in datasets from before them)
    collector_state.npz      where collection stands and the simulator's exact state there
    active_stage_<j>.pt      the active collector's last-round networks of stage j (a
                             one-stage module's weights; :func:`active_networks`), while
                             the stage collects, and after it with network.warm_start
    mapped/                  images.npy, segments.npy: every frame uncompressed, for training
                             from memory-mapped frames (:meth:`TrajectoryStore.load`); remade
                             from the trajectory files by every such load

Each file appears atomically (:mod:`srlab.data.npzio`), so a killed collector loses at most the
trajectory in flight, and the next run resumes from ``collector_state.npz``.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from srlab.data.npzio import read_npz, write_npz

STATE_FILE = "collector_state.npz"
MAPPED_DIR = "mapped"  # (under the dataset folder: see the module doc)
_TRAJ = re.compile(r"traj_(\d+)\.npz$")


def active_networks(root: Path, stage: int) -> Path:
    """Where the active collector keeps stage ``stage``'s last-round networks under the
    dataset folder ``root``: its rounds resume from them, and with ``network.warm_start`` the
    final fit starts from them."""
    return Path(root) / f"active_stage_{stage}.pt"


def read_active_networks(root: Path, stage: int, map_location=None) -> dict:
    """The state dict :func:`active_networks` names; an unreadable file is a
    :class:`DatasetError` naming it."""
    import torch  # (only where networks are read: the dataset itself needs no torch)

    path = active_networks(root, stage)
    try:
        return torch.load(path, map_location=map_location)
    except (OSError, RuntimeError) as err:
        raise DatasetError(f"{path}: unreadable active-collection networks ({err})") from None


# Segment group of the gripper and what it holds (never moved by an augmentation).
FIXED_GROUP = 63


def pack_segments(classes: np.ndarray, groups: np.ndarray, n_groups: int) -> np.ndarray:
    """One uint8 map of a frame's two segmentations: ``classes`` (0 table, 1 objects the stage
    is not about, 2 the rest) in the low two bits; ``groups`` (0 table, 1..n_groups the
    placed objects that rest on each other, n_groups + 1 the gripper and what it holds) in
    the high six, the last as :data:`FIXED_GROUP`."""
    if n_groups >= FIXED_GROUP:
        raise ValueError(f"at most {FIXED_GROUP - 1} object groups, got {n_groups}")
    high = np.where(groups > n_groups, FIXED_GROUP, groups).astype(np.uint8)
    return (classes.astype(np.uint8) & 3) | (high << 2)


def segment_classes(segments: np.ndarray) -> np.ndarray:
    """0 table, 1 objects the stage is not about, 2 the rest (see :func:`pack_segments`)."""
    return segments & 3


def segment_groups(segments: np.ndarray) -> np.ndarray:
    """0 table, 1..62 object groups, :data:`FIXED_GROUP` the gripper and what it holds."""
    return segments >> 2


class DatasetError(ValueError):
    """A dataset file is corrupt or does not match this run."""


@dataclass
class Frames:
    """All frames of the dataset, in (stage, trajectory, step) order.

    images (N, H, W, 3) uint8; poses, bottlenecks (N, 4) world; stages, trajectories (N,);
    segments (N, H, W) uint8 (see the module doc).
    """

    images: np.ndarray
    segments: np.ndarray
    poses: np.ndarray
    bottlenecks: np.ndarray
    stages: np.ndarray
    trajectories: np.ndarray

    def __len__(self) -> int:
        return len(self.stages)


def available_memory() -> int:
    """Bytes of memory available to a new allocation: Linux's MemAvailable, else half of the
    physical memory."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") // 2


class TrajectoryStore:
    def __init__(self, root: Path):
        self.root = Path(root)
        self._frames: dict[int, int] | None = None  # per stage, read once, then kept up to date

    def path(self, stage: int, index: int) -> Path:
        return self.root / f"stage_{stage}" / f"traj_{index:05d}.npz"

    def write(self, stage: int, index: int, images: np.ndarray, poses: np.ndarray,
              bottleneck: np.ndarray, segments: np.ndarray, meta: dict | None = None) -> None:
        path = self.path(stage, index)
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.exists():
            # A trajectory rewritten after a resume: count from disk again, not twice.
            self._frames = None
        write_npz(path, {"images": images, "poses": poses, "bottleneck": bottleneck,
                         "segments": segments},
                  {"stage": stage, "index": index, "frames": len(poses), **(meta or {})},
                  compress=True)
        if self._frames is not None:
            self._frames[stage] = self._frames.get(stage, 0) + len(poses)

    def frames(self, stage: int) -> int:
        """Frames on disk for ``stage``: the files' meta read once, then counted as written."""
        if self._frames is None:
            self._frames = {j: s["frames"] for j, s in self.sizes().items()}
        return self._frames.get(stage, 0)

    def files(self) -> list[tuple[int, int, Path]]:
        """(stage, index, path) of every trajectory, sorted."""
        out = []
        for stage_dir in sorted(self.root.glob("stage_*")):
            stage = int(stage_dir.name.split("_")[1])
            for p in stage_dir.iterdir():
                m = _TRAJ.match(p.name)
                if m:
                    out.append((stage, int(m.group(1)), p))
        return sorted(out)

    def read(self, path: Path) -> dict[str, np.ndarray]:
        try:
            arrays, _ = read_npz(path)
            if arrays["images"].ndim != 4 or len(arrays["images"]) != len(arrays["poses"]):
                raise ValueError("images and poses disagree")
            return arrays
        except (zipfile.BadZipFile, zlib.error, KeyError, ValueError, OSError, EOFError) as err:
            raise DatasetError(f"{path}: corrupt trajectory file ({err})") from None

    def load(self, mapped: bool = False) -> Frames:
        """Every frame, images and segments read into arrays of the whole dataset's size one
        trajectory at a time (the memory of one dataset and one trajectory at the most).
        ``mapped``: those arrays are files under :data:`MAPPED_DIR`, uncompressed, and come
        back as read-only memory maps, so that memory holds one trajectory's frames however
        large the dataset is (the system caches the pages it has room for); poses and labels
        stay in memory. Each such load writes new files and moves them into place, so maps
        that an earlier load returned stay valid."""
        files = self.files()
        if not files:
            raise DatasetError(f"{self.root}: no trajectories collected yet")
        total = sum(size["frames"] for size in self.sizes().values())
        parts = {k: [] for k in ("poses", "bottlenecks", "stages", "trajectories")}
        frames: dict[str, np.ndarray] = {}
        at = 0
        for t, (stage, _, path) in enumerate(files):
            arrays = self.read(path)
            n = len(arrays["poses"])
            for key in ("images", "segments"):
                if key not in frames:
                    shape = (total, *arrays[key].shape[1:])
                    frames[key] = np.lib.format.open_memmap(
                        self._mapped_path(key, ".tmp"), mode="w+", dtype=np.uint8,
                        shape=shape) if mapped else np.empty(shape, np.uint8)
                if arrays[key].shape[1:] != frames[key].shape[1:] or at + n > total:
                    raise DatasetError(f"{path}: {key} {arrays[key].shape} do not match the "
                                       "other trajectories' or the frames the files' meta give")
                frames[key][at:at + n] = arrays[key]
            at += n
            parts["poses"].append(arrays["poses"])
            parts["bottlenecks"].append(np.repeat(arrays["bottleneck"][None], n, axis=0))
            parts["stages"].append(np.full(n, stage, dtype=np.int64))
            parts["trajectories"].append(np.full(n, t, dtype=np.int64))
        if at != total:
            raise DatasetError(f"{self.root}: the trajectory files hold {at} frames, their meta "
                               f"{total}")
        out = {k: np.concatenate(v) for k, v in parts.items()}
        for key, array in frames.items():
            if mapped:
                array.flush()
                self._mapped_path(key, ".tmp").replace(self._mapped_path(key))
                array = np.load(self._mapped_path(key), mmap_mode="r")
            out[key] = array
        return Frames(**out)

    def maps_frames(self, setting: str) -> bool:
        """Whether a load for training maps its frames (``trainer.frames``: memory, mapped,
        or auto: where images and segments would take over a quarter of the memory available)."""
        if setting != "auto":
            return setting == "mapped"
        files = self.files()
        if not files:
            return False
        first = self.read(files[0][2])
        per_frame = first["images"][0].nbytes + first["segments"][0].nbytes
        frames = sum(size["frames"] for size in self.sizes().values())
        return 4 * frames * per_frame > available_memory()

    def _mapped_path(self, key: str, suffix: str = "") -> Path:
        folder = self.root / MAPPED_DIR
        folder.mkdir(exist_ok=True)
        return folder / f"{key}.npy{suffix}"

    def sizes(self) -> dict[int, dict[str, int]]:
        """Per stage: trajectories and frames on disk (from each file's meta, no images read)."""
        out: dict[int, dict[str, int]] = {}
        for stage, _, path in self.files():
            entry = out.setdefault(stage, {"trajectories": 0, "frames": 0})
            entry["trajectories"] += 1
            try:
                with zipfile.ZipFile(path) as zf:
                    entry["frames"] += int(json.loads(zf.read("meta.json"))["frames"])
            except (zipfile.BadZipFile, zlib.error, KeyError, ValueError, OSError) as err:
                raise DatasetError(f"{path}: corrupt trajectory file ({err})") from None
        return out

    def fingerprint(self) -> str:
        """sha256 over every trajectory file's bytes, in order: same data, same fingerprint."""
        digest = hashlib.sha256()
        for stage, index, path in self.files():
            digest.update(f"{stage}/{index}:".encode())
            digest.update(hashlib.sha256(path.read_bytes()).digest())
        return digest.hexdigest()

    # -- collector checkpoint ----------------------------------------------------------------
    def save_state(self, progress: dict, sim_state: dict[str, np.ndarray]) -> None:
        self.root.mkdir(parents=True, exist_ok=True)
        write_npz(self.root / STATE_FILE, {f"sim_{k}": v for k, v in sim_state.items()},
                  {"progress": progress})

    def load_state(self) -> tuple[dict, dict[str, np.ndarray]] | None:
        path = self.root / STATE_FILE
        if not path.exists():
            return None
        try:
            arrays, meta = read_npz(path)
            progress = meta["progress"]
        except (zipfile.BadZipFile, zlib.error, KeyError, TypeError, ValueError, OSError,
                json.JSONDecodeError) as err:
            raise DatasetError(f"{path}: corrupt collector state ({err}); the trajectories "
                               "beside it are intact, move this file away to start over") from None
        return progress, {k[4:]: v for k, v in arrays.items() if k.startswith("sim_")}
