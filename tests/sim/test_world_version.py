"""A run records which version of its task's world it was made in: the fingerprint changes
with any file of the task's scene, the shared world or the robot, and with nothing else."""

import shutil

import pytest

from srlab.config import TASKS_DIR, group_options
from srlab.sim.world import ROBOTS_DIR, world_files, world_fingerprint


@pytest.fixture
def worlds(tmp_path):
    """A copy of cup's, fork's and the shared scene folders and of the robot XMLs."""
    tasks = tmp_path / "tasks"
    for name in ("cup", "fork", "common"):
        shutil.copytree(TASKS_DIR / name, tasks / name)
    robots = shutil.copytree(ROBOTS_DIR, tmp_path / "sim" / "robots")
    return tasks, robots


def test_the_fingerprint_changes_with_the_tasks_scene_and_not_with_another_tasks(worlds):
    tasks, robots = worlds
    before = world_fingerprint("cup", tasks, robots)
    assert before == world_fingerprint("cup", TASKS_DIR, ROBOTS_DIR)  # a copy is the same world
    fork = world_fingerprint("fork", tasks, robots)
    (tasks / "fork" / "scene.xml").write_text((tasks / "fork" / "scene.xml").read_text() + "\n")
    assert world_fingerprint("cup", tasks, robots) == before
    assert world_fingerprint("fork", tasks, robots) != fork
    scene = tasks / "cup" / "scene.xml"
    scene.write_text(scene.read_text() + "<!-- a moved camera -->\n")
    assert world_fingerprint("cup", tasks, robots) != before


@pytest.mark.parametrize("changed", ["common/world.xml", "robots/gripper.xml", "cup/task.py"])
def test_the_fingerprint_changes_with_the_shared_world_the_robot_and_the_task_code(worlds,
                                                                                   changed):
    tasks, robots = worlds
    before = world_fingerprint("cup", tasks, robots)
    folder, name = changed.split("/")
    path = (robots if folder == "robots" else tasks / folder) / name
    path.write_text(path.read_text() + "\n")
    assert world_fingerprint("cup", tasks, robots) != before


def test_compiled_python_and_missing_tasks_do_not_count(worlds):
    tasks, robots = worlds
    before = world_fingerprint("cup", tasks, robots)
    (tasks / "cup" / "__pycache__").mkdir()
    (tasks / "cup" / "__pycache__" / "task.cpython-311.pyc").write_bytes(b"\0" * 8)
    assert world_fingerprint("cup", tasks, robots) == before
    assert world_fingerprint("no_such_task", tasks, robots) is None
    names = [name for name, _ in world_files("cup", tasks, robots)]
    assert {"cup/scene.xml", "cup/task.py", "common/world.xml", "robots/gripper.xml"} <= set(names)


def test_every_task_has_a_world_of_its_own():
    prints = {task: world_fingerprint(task) for task in group_options("task")}
    assert all(p is not None and len(p) == 12 for p in prints.values())
    assert len(set(prints.values())) == len(prints)


def test_a_new_run_records_its_world():
    from srlab.app import run_header
    from srlab.config import compose_config, validate

    header = run_header(validate(compose_config(["task=fork", "logger=none"])), [])
    assert header["world"] == world_fingerprint("fork")
