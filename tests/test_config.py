"""Every option of every config group composes and instantiates; bad values name their key."""

import pytest

from srlab.config import CONF_DIR, ConfigError, compose_config, group_options, validate
from srlab.sim.build import make_robot, make_task

from conftest import run_srlab

# (experiments set keys across groups: tests/test_experiments.py)
GROUPS = sorted(p.name for p in CONF_DIR.iterdir() if p.is_dir() and p.name != "experiment")
OPTIONS = [(g, o) for g in GROUPS for o in group_options(g)]


@pytest.mark.parametrize("group,option", OPTIONS, ids=[f"{g}={o}" for g, o in OPTIONS])
def test_every_option_composes_and_instantiates(group, option):
    cfg = validate(compose_config([f"{group}={option}"]))
    assert getattr(cfg, group) is not None
    task = make_task(cfg.task)
    robot = make_robot(cfg.robot, task)
    try:
        robot.reset(task.sample_placement(__import__("numpy").random.default_rng(0)))
        assert robot.observe().shape == (cfg.robot.image_size, cfg.robot.image_size, 3)
    finally:
        robot.close()


@pytest.mark.parametrize("override,key", [
    ("eval.episodes=-1", "eval.episodes"),
    ("eval.episodes=0", "eval.episodes"),
    ("task.placement.size=[1.6,0.2]", "task.placement.size"),
    ("task.placement.center=[0.65,0.0]", "task.placement.size"),
    ("robot.workspace_high=[0.8,0.25,0.35]", "robot.workspace_high"),
    ("robot.control_hz=7", "robot.control_hz"),
    ("phase=train_everything", "phase"),
    ("task.keypoints=2", "task.keypoints"),
    ("collector.yaw_distribution=normal", "collector.yaw_distribution"),
    ("collector.near_flip_share=1.5", "collector.near_flip_share"),
    ("network.stage_downsample=0", "network.stage_downsample"),
    ("network.input_norm=whiten", "network.input_norm"),
    ("network.stage_input_norm=whiten", "network.stage_input_norm"),
    ("trainer.frames=disk", "trainer.frames"),
])
def test_bad_values_fail_at_compose_time_naming_the_key(override, key):
    with pytest.raises(ConfigError, match=rf"^{key}:"):
        validate(compose_config([override]))


def test_stack_stage_count_is_validated():
    assert validate(compose_config(["task=stack", "task.stages=2"])).task.stages == 2
    with pytest.raises(ConfigError, match=r"^task.stages:"):
        validate(compose_config(["task=stack", "task.stages=3"]))


def test_unknown_key_is_rejected():
    with pytest.raises(Exception, match="placment"):
        compose_config(["task.placment.size=[0.1,0.1]"])


def test_unknown_task_is_one_line_listing_the_tasks(tmp_path):
    result = run_srlab("task=nope", f"hydra.run.dir={tmp_path}")
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert "task=nope" in lines[0] and all(t in lines[0] for t in group_options("task"))
    assert "Traceback" not in result.stderr


def test_bad_value_from_the_command_line_is_one_line(tmp_path):
    result = run_srlab("eval.episodes=-3", "phase=oracle", f"hydra.run.dir={tmp_path}")
    assert result.returncode == 2
    assert result.stderr.strip().splitlines()[-1].startswith("srlab: error: eval.episodes:")
    assert "Traceback" not in result.stderr


def test_cfg_job_prints_the_composed_config():
    result = run_srlab("task=stack", "--cfg", "job")
    assert result.returncode == 0, result.stderr
    assert "name: stack" in result.stdout and "stages: 4" in result.stdout


def test_the_readmes_table_of_what_the_simulator_lends_training_gives_the_present_defaults():
    import re

    from omegaconf import OmegaConf

    from srlab.config import REPO_ROOT

    from conftest import typed_config

    text = (REPO_ROOT / "README.md").read_text()
    section = text.split("### What the simulator lends training")[1].split("\n### ")[0]
    rows = re.findall(r"^\| `([a-z_.]+)` \| [^|]+ \| ([^|]+) \| ([^|]+) \|$", section, re.M)
    assert len(rows) >= 6, "the README's table of simulator uses is missing"
    cfg = OmegaConf.structured(typed_config())
    for key, default, off in rows:
        value = OmegaConf.select(cfg, key)
        assert value is not None, f"README names {key}, which the config does not have"
        assert float(value) == float(default), f"README: {key} defaults to {default}, config {value}"
        assert float(off) == 0, key
