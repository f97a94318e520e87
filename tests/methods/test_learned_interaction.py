"""Learned interaction (eval.interaction=learned, srlab/methods/learned_interaction.py): its
keys, the operator's interaction demos (start near the bottleneck, the stage done, determinism),
and an evaluation of a finished run that learns and acts them closed-loop, recorded apart from
the main evaluation."""

import json

import numpy as np
import pytest

from srlab.config import ConfigError
from srlab.demonstration.operator import ScriptedOperator
from srlab.methods.learned_interaction import give_interaction, stage_dir
from srlab.seeding import demo_rng

from conftest import SMOKE_RUN, copy_run, run_srlab, typed_config


@pytest.mark.parametrize("override,key", [("eval.interaction=learnt", "eval.interaction"),
                                          ("eval.interaction_demos=0", "eval.interaction_demos"),
                                          ("eval.interaction_start=[0.01,0.005]",
                                           "eval.interaction_start")])
def test_a_bad_value_names_its_key(override, key):
    with pytest.raises(ConfigError, match=f"^{key}: "):
        typed_config(override)


def test_an_interaction_demo_starts_near_the_bottleneck_and_does_the_stage(world):
    cfg, task, robot = world("task=cup")
    demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(0)))
    for stage in (0, 1):
        arrays, attempt = give_interaction(task, robot, demo, 0, stage, 0, (0.01, 0.005, 5.0), 3)
        assert attempt == 0 and task.progress(robot) == stage + 1
        images, actions = arrays["images"], arrays["actions"]
        interaction = len(demo.interaction_actions[stage])
        assert len(images) == len(actions) > interaction  # the correction, then the interaction
        np.testing.assert_allclose(actions[-interaction:], demo.interaction_actions[stage])
        correction = actions[:-interaction]
        assert np.all(np.abs(correction[:, :3]) <= cfg.robot.max_linear_speed + 1e-6)
        assert np.abs(correction[:, :3]).max() > 0  # it did start off the bottleneck
        again, _ = give_interaction(task, robot, demo, 0, stage, 0, (0.01, 0.005, 5.0), 3)
        np.testing.assert_array_equal(again["images"], images)
        other, _ = give_interaction(task, robot, demo, 0, stage, 1, (0.01, 0.005, 5.0), 3)
        assert not np.array_equal(other["images"][0], images[0])


def test_a_finished_run_evaluated_with_learned_interactions(finished_run, tmp_path):
    run_dir = copy_run(finished_run, tmp_path / "run")
    before = (run_dir / "results.json").read_bytes()
    args = ("phase=eval", *SMOKE_RUN, "eval.interaction=learned", "eval.interaction_demos=2",
            "eval.episodes=2", f"hydra.run.dir={run_dir}")
    result = run_srlab(*args)
    assert result.returncode == 0, result.stderr[-2000:]
    record = json.loads((run_dir / "evals" / "001" / "record.json").read_text())
    facts = record["interaction"]
    assert facts["kind"] == "learned" and facts["demos_per_stage"] == 2
    assert len(facts["steps_per_stage"]) == 2 and facts["resets"] >= 4
    assert not record["main"] and (run_dir / "results.json").read_bytes() == before
    for stage in (0, 1):
        where = stage_dir(run_dir, stage)
        assert (where / "policy.ckpt").exists() and not (where / "checkpoints").exists()
        assert sorted(p.name for p in (where / "demos").iterdir()) == ["demo_000.npz",
                                                                       "demo_001.npz"]
    for episode in record["per_episode"]:
        for alignment in episode["alignments"]:
            assert "progress_after" in alignment
    kept = (stage_dir(run_dir, 0) / "demos" / "demo_000.npz").stat().st_mtime_ns
    again = run_srlab(*args)
    assert again.returncode == 0, again.stderr[-2000:]
    assert (stage_dir(run_dir, 0) / "demos" / "demo_000.npz").stat().st_mtime_ns == kept
    second = json.loads((run_dir / "evals" / "002" / "record.json").read_text())
    assert [e["success"] for e in second["per_episode"]] == \
        [e["success"] for e in record["per_episode"]]
    summary = run_srlab(str(run_dir), module="srlab.evaluation.summary")
    assert "interaction=learned" in summary.stdout
    bc = run_srlab("method=bc", "method.demos=1", *SMOKE_RUN, "eval.interaction=learned",
                   f"hydra.run.dir={tmp_path / 'bc'}")
    assert bc.returncode == 2 and bc.stderr.strip().startswith("srlab: error: eval.interaction:")


def test_the_evaluation_acts_a_followed_interaction_closed_loop_on_every_steps_image(world):
    from srlab.evaluation.evaluate import run_episode
    from srlab.evaluation.policy import Act

    cfg, task, robot = world("task=cup")
    demo = ScriptedOperator(task, robot).demonstrate(task.sample_placement(demo_rng(0)))
    seen = []

    class FiresAtOnce:
        def reset(self):
            self.stage = 0

        def act(self, observation):
            rise = np.array([0.0, 0.0, 0.02, 0.0, 0.0])
            left = 6  # steps after this one: 7 in all

            def follow(o):
                nonlocal left
                if left == 0:
                    return None
                left -= 1
                seen.append((o.step, o.wrist.copy()))
                return rise

            seen.append((observation.step, observation.wrist.copy()))
            stage, self.stage = self.stage, self.stage + 1
            return Act(rise[None], stage=stage, replay=True, done=stage == 1, follow=follow)

    record = run_episode(task, robot, FiresAtOnce(), demo, task.sample_placement(demo_rng(1)),
                         200)
    assert [s for s, _ in seen] == list(range(14)) and robot.steps == 14
    assert not np.array_equal(seen[0][1], seen[6][1])  # each step's own image (it rose)
    assert [a["step"] for a in record["alignments"]] == [0, 7] and record["end"] == "done"
