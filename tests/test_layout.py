"""The package layout: each subpackage imports only from those below it, and no module imports
itself back through others."""

import ast
from pathlib import Path

import pytest

import srlab

ROOT = Path(srlab.__file__).resolve().parent
# Lowest first. A module may import from its own layer (no cycles, below) and any layer under it.
LAYERS = [
    {"srlab.config", "srlab.seeding"},
    {"srlab.sim"},
    {"srlab.data"},
    {"srlab.demonstration"},
    {"srlab.learning"},
    {"srlab.collectors"},
    {"srlab.evaluation"},
    {"srlab.methods"},
    {"srlab.tools"},
    {"srlab.run_dir", "srlab.app", "srlab.envs", "srlab.__main__", "srlab.report"},
]


def _modules() -> dict[str, Path]:
    out = {}
    for path in ROOT.rglob("*.py"):
        parts = path.relative_to(ROOT.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def _imports(path: Path, top_level_only: bool) -> set[str]:
    tree = ast.parse(path.read_text())
    nodes = tree.body if top_level_only else ast.walk(tree)
    found = set()
    for node in nodes:
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("srlab"):
            found.add(node.module)
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.startswith("srlab"))
    return found


def _layer(module: str) -> int:
    for i, layer in enumerate(LAYERS):
        if any(module == p or module.startswith(p + ".") for p in layer):
            return i
    raise AssertionError(f"{module} belongs to no layer of tests/test_layout.py")


def test_every_import_points_down_or_sideways():
    modules = _modules()
    upward = []
    for name, path in modules.items():
        if name == "srlab":
            continue
        for target in _imports(path, top_level_only=False):
            if target != "srlab" and _layer(target) > _layer(name):
                upward.append(f"{name} -> {target}")
    assert not upward, upward


def test_no_import_cycles():
    modules = _modules()
    graph = {name: {t for t in _imports(path, top_level_only=True) if t in modules}
             for name, path in modules.items()}
    done, stack = set(), []

    def visit(node):
        if node in stack:
            raise AssertionError(" -> ".join(stack[stack.index(node):] + [node]))
        if node in done:
            return
        stack.append(node)
        for nxt in graph[node]:
            visit(nxt)
        stack.pop()
        done.add(node)

    for name in graph:
        visit(name)


def test_runs_made_before_the_move_still_fit_their_commands(tmp_path):
    from srlab.run_dir import MOVED_TARGETS, check_fits_run, config_dict
    from srlab.config import compose_config, validate
    from srlab.evaluation.results import RecordError

    cfg = validate(compose_config(["collector=random"]))
    config = config_dict(cfg)
    old_paths = {new: old for old, new in MOVED_TARGETS.items()}
    for group in ("robot", "collector", "network"):
        config[group]["_target_"] = old_paths[config[group]["_target_"]]
    check_fits_run(cfg, {"config": config}, tmp_path)  # the same classes: accepted
    config["robot"]["_target_"] = "my_lab.robots.OtherArm"
    with pytest.raises(RecordError, match="robot._target_"):
        check_fits_run(cfg, {"config": config}, tmp_path)


def test_no_module_over_400_lines():
    long = {name: n for name, path in _modules().items()
            if (n := len(path.read_text().splitlines())) > 400}
    assert not long, long
