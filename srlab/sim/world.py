"""Which version of a task's world (its scene) a run was made in.

A run's numbers hold only for the world it was made in: a moved camera, a new lift, a changed
friction makes another experiment. ``world_fingerprint`` hashes the files that define a task's
world, so results.json can record it (``world``) and the report can keep runs of different
worlds apart.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from srlab.config import TASKS_DIR

ROBOTS_DIR = Path(__file__).resolve().parent / "robots"
# The folder every scene includes (the table, the lights, the wrist camera's defaults).
COMMON_DIR = "common"
FINGERPRINT_CHARS = 12


def world_files(task: str, tasks_dir: Path = TASKS_DIR,
                robots_dir: Path = ROBOTS_DIR) -> list[tuple[str, Path]]:
    """The files that define ``task``'s world: everything in ``tasks_dir/<task>/`` (scene XML,
    task.py, its config and assets) and in ``tasks_dir/common/``, and the robot XMLs in
    ``robots_dir``. Returns (name, path) pairs sorted by name, where the name is the path
    relative to its folder's parent (``cup/scene.xml``, ``robots/gripper.xml``); compiled Python
    is left out. Empty when the task has no folder."""
    if not (Path(tasks_dir) / task).is_dir():
        return []
    found = []
    for folder in (Path(tasks_dir) / task, Path(tasks_dir) / COMMON_DIR):
        found += [(p.relative_to(folder.parent).as_posix(), p) for p in folder.rglob("*")
                  if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"]
    found += [(p.relative_to(Path(robots_dir).parent).as_posix(), p)
              for p in Path(robots_dir).glob("*.xml")]
    return sorted(found)


def world_fingerprint(task: str, tasks_dir: Path = TASKS_DIR,
                      robots_dir: Path = ROBOTS_DIR) -> str | None:
    """A short hash (12 hex digits) of the names and contents of :func:`world_files`, or None
    for a task with no folder under ``tasks_dir``."""
    files = world_files(task, tasks_dir, robots_dir)
    if not files:
        return None
    digest = hashlib.sha256()
    for name, path in files:
        # (the name and the size first, so that moving bytes between files changes the hash)
        content = path.read_bytes()
        digest.update(f"{name}\0{len(content)}\0".encode())
        digest.update(content)
    return digest.hexdigest()[:FINGERPRINT_CHARS]
