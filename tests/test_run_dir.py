"""Which commands fit a run directory's run (srlab/run_dir.py)."""

import pytest

from srlab.config import compose_config, config_dict, validate
from srlab.evaluation.results import RecordError
from srlab.run_dir import check_fits_run


def _recorded_before_task_light_share(task: str) -> dict:
    """A run's config as recorded before ``collector.light_share`` could be null: 0.0, the
    scene's light, and no ``task.light_share``."""
    config = config_dict(validate(compose_config([f"task={task}"])))
    config["collector"]["light_share"] = 0.0
    del config["task"]["light_share"]
    return {"config": config}


def test_a_null_collector_key_fits_a_run_made_with_the_value_it_stands_for(tmp_path):
    # cup's share is 0: the run's own command fits it, also with the share given.
    cup = _recorded_before_task_light_share("cup")
    check_fits_run(validate(compose_config(["task=cup"])), cup, tmp_path)
    check_fits_run(validate(compose_config(["task=cup", "collector.light_share=0"])), cup,
                   tmp_path)
    # fork's is 0.5 now: a fork run made under the scene's light needs its own value again.
    fork = _recorded_before_task_light_share("fork")
    with pytest.raises(RecordError, match=r"collector.light_share=0.5: .* made with "
                                          r"collector.light_share=0.0"):
        check_fits_run(validate(compose_config(["task=fork"])), fork, tmp_path)
    check_fits_run(validate(compose_config(["task=fork", "collector.light_share=0"])), fork,
                   tmp_path)
