"""What an evaluation changed from a clean one, as the summary's and the report's rows name it
(:func:`evaluation_label`): its perturbations, its oracle parts, its interaction, and every
test-time setting of the Self-Replay controller (the ``network.*`` and ``head.*`` keys of
:data:`srlab.config.test_time.TEST_TIME_KEYS`) whose value differs from the present defaults;
and what a run was made with that its command did not set and the present defaults give
differently (:func:`made_with`: a default changed since the run was made).

The present defaults, not the run's own config (the record's ``controller``, written by
srlab/app.py, compares with that one): a default that changed after a run was made would
otherwise give the same setting two names, and two settings one. Labels are computed when the
records are read; the records are not changed.
"""

from __future__ import annotations

import dataclasses
import functools

from srlab.config.run import LightingConfig
from srlab.config.test_time import (MADE_BEFORE, MADE_LIKE, TEST_TIME_BEFORE, flat, in_effect,
                                    is_test_time)

# The methods whose test-time controller reads the controller settings
# (srlab/methods/self_replay.py; the baselines and the oracle read none of them).
CONTROLLER_METHOD = "self_replay"
# The head of a run that recorded none (summary's: runs from before the head group).
OLD_HEAD = "velocity"


# Keys of a run's config that :func:`made_with` does not compare with the present defaults: the
# seed (a column of its own) and where its data came from. (Nor class paths, ``_target_``: a
# class that moved is the same setting, one that changed changes its group's name too.)
NOT_MADE_WITH = ("seed", "data_from")


def _controller_keys(config: dict) -> dict:
    return {k: v for k, v in flat(config).items()
            if k.startswith(("network.", "head.")) and is_test_time(k)}


@functools.lru_cache(maxsize=None)
def present_defaults(head: str) -> dict:
    """The controller settings the present checkout composes for a run of ``head`` (a
    ``head`` option). Composed once per head in a process: no task, method, network or
    experiment option sets one of them, the head's YAML sets ``head.reached_threshold``
    (pose_log's 0.9). A head this checkout lacks: the network's settings only (its
    threshold's default is not known)."""
    composed, groups = _composed((f"head={head}",)), ("network.", "head.")
    if composed is None:
        composed, groups = _composed(()), ("network.",)
    return {k: v for k, v in _controller_keys(composed).items() if k.startswith(groups)}


@functools.lru_cache(maxsize=None)
def _composed(overrides: tuple[str, ...]) -> dict | None:
    """The present checkout's config (flat) for a run's ``overrides``; None if it cannot
    compose them (an option or key it no longer has)."""
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from srlab.config import ConfigError, compose_config, config_dict, validate

    try:
        return flat(config_dict(validate(compose_config(list(overrides)))))
    except (HydraException, OmegaConfBaseException, ConfigError):
        return None


def _run_overrides(run: dict) -> tuple[str, ...]:
    """The overrides of a run's command that shape the run itself (not Hydra's, not a
    test-time key, not its seed or data source)."""
    keep = []
    for text in run.get("overrides") or []:
        key = text.split("=", 1)[0].lstrip("+~")
        if not (key.startswith("hydra") or is_test_time(key) or key in NOT_MADE_WITH):
            keep.append(text)
    return tuple(keep)


def made_with(run: dict) -> dict:
    """The settings (flat key -> value) ``run`` (a results.json) was made with that its own
    command did not give and that the present defaults give differently: the run is not a
    run of its command as this checkout would make it. Test-time keys are not compared
    (:func:`controller_changes` names those per evaluation), nor keys the run did not record
    (added to srlab since; those of :data:`MADE_BEFORE` and :data:`MADE_LIKE`, where the run
    recorded the key's group, with the value they give) or the present
    config lacks (removed); ``{"config": "?"}`` where this checkout cannot compose the run's
    overrides at all."""
    made = flat(run.get("config") or {})
    if not made:
        return {}
    groups = {k.rsplit(".", 1)[0] for k in made}
    made = {**{k: v for k, v in MADE_BEFORE.items() if k.rsplit(".", 1)[0] in groups}, **made}
    made.update({k: made[source] for k, source in MADE_LIKE.items()
                 if k not in made and source in made and k.rsplit(".", 1)[0] in groups})
    present = _composed(_run_overrides(run))
    if present is None:
        return {"config": "?"}
    made, present = in_effect(made), in_effect(present)
    return {k: v for k, v in sorted(made.items())
            if k in present and present[k] != v and not is_test_time(k)
            and not k.endswith("_target_") and k.split(".")[0] not in NOT_MADE_WITH}


def made_with_label(run: dict) -> str:
    """:func:`made_with` as one label (``network.shuffle_others=0.8``); empty for none."""
    return " ".join(f"{k}={v}" for k, v in made_with(run).items())


def made_with_note(row: dict) -> list[str]:
    """What a summary row (or entry) shows of its ``made_with`` label beside its overrides:
    ``["made with <label>"]``, or nothing."""
    return [f"made with {row['made_with']}"] if row.get("made_with") else []


def _command_values(overrides) -> dict:
    """``key=value`` overrides of a command as Hydra types their values (the last one wins)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    parser, out = OverridesParser.create(), {}
    for text in overrides or []:
        try:
            override = parser.parse_override(text)
        except Exception:  # (a value Hydra would have refused: that command did not run)
            continue
        if not override.is_delete():
            out[override.key_or_group] = override.value()
    return out


def controller_settings(record: dict, run: dict | None = None) -> dict:
    """The controller settings (``network.*``, ``head.*`` test-time keys; key -> value) that
    evaluation ``record`` of ``run`` (its results.json) ran with, for every key the present
    checkout has. Each from the record's ``test_time_config``; a key it lacks (one that was
    not a test-time key yet, or records from before there was one) from the evaluation's
    command (a key not yet test-time could be set on a run that had not recorded it), else
    the run's recorded config, else :data:`TEST_TIME_BEFORE` where the run recorded a config
    without it; else the key was added with the default that runs had."""
    run = run or {}
    given = record.get("test_time_config") or {}
    command = _command_values(record.get("command_overrides"))
    made = run.get("config")
    made_keys = _controller_keys(made or {})
    out = {}
    for key, default in present_defaults(run.get("head") or OLD_HEAD).items():
        if key in given:
            value = given[key]
        elif key in command:
            value = command[key]
        elif key in made_keys:
            value = made_keys[key]
        elif made is not None:
            value = TEST_TIME_BEFORE.get(key, default)
        else:  # (a run that recorded no config: nothing is known, nothing is named)
            value = default
        if isinstance(default, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)  # (15 on a command line is the 15.0 a config records)
        out[key] = value
    return out


def controller_changes(record: dict, run: dict | None = None) -> dict:
    """The controller settings of ``record`` (:func:`controller_settings`) whose value is not
    the present default; none for an evaluation of a method that has no such controller."""
    method = record.get("method") or (run or {}).get("method") or CONTROLLER_METHOD
    if record.get("kind") == "oracle" or not method.startswith(CONTROLLER_METHOD):
        return {}
    defaults = present_defaults((run or {}).get("head") or OLD_HEAD)
    return {k: v for k, v in controller_settings(record, run).items() if v != defaults[k]}


def _light(test_time: dict) -> str:
    """`` (azimuth_deg=60.0, ...)``: the moved light's settings in ``test_time`` (a record's
    ``test_time_config``) that are not the default moved light's; empty if none."""
    keys = {f.name: f"eval.lighting.{f.name}" for f in dataclasses.fields(LightingConfig)}
    defaults = {f.name: f.default for f in dataclasses.fields(LightingConfig)}
    changed = [f"{name}={test_time[key]}" for name, key in keys.items()
               if name != "moved" and test_time.get(key, defaults[name]) != defaults[name]]
    return f" ({', '.join(changed)})" if changed else ""


def evaluation_label(record: dict, run: dict | None = None) -> str:
    """What evaluation ``record`` of ``run`` (its results.json; None: a record alone, nothing
    recorded but the record) changed from a clean one at the present defaults: perturbations,
    controller settings, oracle parts, interaction; ``-`` for none."""
    p = record.get("perturbations") or {}
    parts = []
    if p.get("distractors"):
        parts.append(f"distractors={p['distractors']}")
    if p.get("lighting_moved"):
        parts.append("lighting moved" + _light(record.get("test_time_config") or {}))
    if p.get("disturbance"):
        parts.append("disturbance")
    parts += [f"{k}={v}" for k, v in sorted(controller_changes(record, run).items())]
    if record.get("oracle_parts"):
        parts.append("oracle=" + "+".join(record["oracle_parts"]))
    if (record.get("interaction") or {}).get("kind", "replay") != "replay":
        parts.append(f"interaction={record['interaction']['kind']}")
    return ", ".join(parts) or "-"
