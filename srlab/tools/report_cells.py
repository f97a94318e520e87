"""The report's runs and cells: which run directories the given paths hold, which experiment
each run belongs to, the cells its sweep asks for (``conf/experiment/<name>.yaml``) and what the
experiment's config makes of each, and the pages (:class:`Page`) with every row in its cell and
every run not mixed in, with why (see :mod:`srlab.tools.report`)."""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass, field
from pathlib import Path

from omegaconf import OmegaConf

from srlab.config import CONF_DIR, compose_config, validate
from srlab.config.test_time import flat, is_test_time
from srlab.evaluation.paper import paper_success
from srlab.evaluation.results import ERROR_FILE, RESULTS_FILE, RecordError, read_json
from srlab.evaluation.labels import made_with_note
from srlab.evaluation.summary import evaluation_label, load_runs, method_label, summary_rows
from srlab.methods.method import make_method
from srlab.sim.world import world_fingerprint

MISSING = "not yet measured"
OTHER_RUNS = "other_runs"
# Keys whose value is part of the method's key (Method.key: self_replay_<collector>,
# bc_<demos>), so a label that shows the method need not repeat them.
IN_METHOD_KEY = ("method", "method.demos", "collector")


@dataclass
class Cell:
    """One cell of an experiment's table: its params (key -> value as the sweep spells them),
    what the experiment's config makes of it (:func:`expected_cell`), the rows measured there
    (the cell's own first, if any) and the runs that did not give one: (dir, seed, why)."""

    values: dict[str, str]
    expected: dict | None
    own: dict | None = None
    more: list[dict] = field(default_factory=list)
    problems: list[tuple[str, object, str]] = field(default_factory=list)


@dataclass
class Page:
    """A page of the report: an experiment (with its sweep's ``grid``) or the other runs."""

    name: str
    grid: dict[str, list[str]] | None = None
    entries: list[dict] = field(default_factory=list)
    cells: list[Cell] = field(default_factory=list)
    extra: list[dict] = field(default_factory=list)  # rows outside the grid
    other_world: list[tuple[str, str]] = field(default_factory=list)  # dir, why
    incomplete: list[tuple[str, str]] = field(default_factory=list)  # dir, why
    shown: list[tuple[str, str, str]] = field(default_factory=list)  # dir, record, what

    @property
    def keys(self) -> list[str]:
        """The grid's keys but the seed: what tells its cells apart."""
        return [k for k in (self.grid or {}) if k != "seed"]


# -- finding and sorting runs --------------------------------------------------------------------
def _is_run_dir(path: Path) -> bool:
    return any((path / name).exists() for name in (RESULTS_FILE, ERROR_FILE, ".hydra"))


def find_run_dirs(paths: list[Path], depth: int = 3) -> tuple[list[Path], list[tuple[str, str]]]:
    """The run directories in ``paths``: a path that is one (results.json, error.json or a
    Hydra job's .hydra/) stays, any other is searched ``depth`` levels down (a sweep holds its
    jobs, an experiment's folder its sweeps). Returns them, job folders in number order, and
    (path, why) for each path that held none."""
    found, empty = [], []

    def order(p: Path):
        return (not p.name.isdigit(), int(p.name) if p.name.isdigit() else 0, p.name)

    def walk(path: Path, left: int) -> list[Path]:
        if _is_run_dir(path):
            return [path]
        if left == 0:
            return []
        children = sorted((c for c in path.iterdir() if c.is_dir() and not c.name.startswith(".")),
                          key=order)
        return [d for c in children for d in walk(c, left - 1)]

    for path in map(Path, paths):
        dirs = walk(path, depth) if path.is_dir() else []
        found += dirs
        if not dirs:
            empty.append((str(path), "not a directory" if not path.is_dir() else
                          "no run directory in it"))
    return list(dict.fromkeys(found)), empty


def dir_overrides(run_dir: Path) -> list[str]:
    """The overrides a run directory was made with: from results.json, else its failed job's
    error.json, else the first Hydra record under .hydra/ (a job that left nothing else)."""
    for name in (RESULTS_FILE, ERROR_FILE):
        try:
            if (run_dir / name).is_file():
                return list(read_json(run_dir / name).get("overrides") or [])
        except RecordError:
            pass
    for path in sorted((run_dir / ".hydra").glob("**/overrides.yaml")):
        return [str(o) for o in OmegaConf.load(path)]
    return []


def _override_values(overrides: list[str]) -> dict[str, str]:
    pairs = (o.lstrip("+~").split("=", 1) for o in overrides if "=" in o)
    return {k: v for k, v in pairs}


def experiment_of(overrides: list[str]) -> str:
    """The experiment a run belongs to (``experiment=<name>``), or :data:`OTHER_RUNS`."""
    return _override_values(overrides).get("experiment") or OTHER_RUNS


def normalised(value) -> str:
    """A value as cells compare them: a string, stripped, lower case (false, False)."""
    return str(value).strip().lower()


def _config_value(config: dict, key: str):
    node = config
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node.get("name") if isinstance(node, dict) else node  # a group: its option's name


def cell_values(entry: dict | None, overrides: list[str], keys: list[str]) -> tuple:
    """The normalised values of ``keys`` for a run: an ``eval.*`` key from the evaluation's
    test-time config, any other from the run's config (a group by its option's name), else
    from ``overrides``; None where none has it."""
    given = _override_values(overrides)
    out = []
    for key in keys:
        value = None
        if entry is not None:
            test_time = entry["evaluation_record"].get("test_time_config") or {}
            value = test_time.get(key) if key.startswith("eval.") else None
            if value is None:
                value = _config_value(entry["results"].get("config") or {}, key)
        value = given.get(key) if value is None else value
        out.append(None if value is None else normalised(value))
    return tuple(out)


def sweep_grid(name: str) -> dict[str, list[str]] | None:
    """The sweep params of ``conf/experiment/<name>.yaml`` (key -> values), or None if there is
    no such experiment."""
    path = CONF_DIR / "experiment" / f"{name}.yaml"
    if not path.is_file():
        return None
    params = OmegaConf.select(OmegaConf.load(path), "hydra.sweeper.params") or {}
    return {str(k): [v.strip() for v in str(values).split(",")] for k, values in params.items()}


@functools.lru_cache(maxsize=None)
def _composed(name: str, items: tuple[tuple[str, str], ...]):
    try:
        return validate(compose_config([f"experiment={name}", *(f"{k}={v}" for k, v in items)]))
    except Exception:  # ConfigError, and Hydra's own: a cell that does not compose has no facts
        return None


def expected_cell(name: str, values: dict[str, str]) -> dict | None:
    """What experiment ``name``'s config makes of a cell (``values``: key -> value as the
    sweep spells them): ``task``, ``method`` (its key), ``evaluation`` (summary's label of the
    evaluation it asks for, the controller settings it sets among it), ``eval_seed`` and
    ``paper`` (the paper's number for a clean evaluation, else None); None if the cell does
    not compose.

    Composed without the task where the grid has one: no method's key nor controller setting
    depends on the task, and it saves a Hydra composition per task."""
    cfg = _composed(name, tuple((k, v) for k, v in values.items() if k != "task"))
    if cfg is None:
        return None
    task = values.get("task", cfg.task.name)
    key = "oracle" if cfg.phase == "oracle" else make_method(cfg).key(cfg)
    e = cfg.eval
    test_time = {k: v for k, v in flat(OmegaConf.to_container(OmegaConf.structured(cfg))).items()
                 if is_test_time(k)}
    evaluation = evaluation_label({
        "kind": "oracle" if key == "oracle" else "eval", "method": key,
        "perturbations": {"distractors": e.distractors, "lighting_moved": e.lighting.moved,
                          "disturbance": e.disturbance}, "test_time_config": test_time,
        "oracle_parts": list(e.oracle), "interaction": {"kind": e.interaction}},
        {"head": cfg.head.name})
    stages = getattr(cfg.task, "stages", None) if task == cfg.task.name else None
    clean = evaluation == "-" and key != "oracle"
    return {"task": task, "method": key, "evaluation": evaluation, "eval_seed": e.seed,
            "paper": paper_success(key, task, stages) if clean else None}


# -- building the pages ---------------------------------------------------------------------------
def _world_problem(entry: dict, present) -> str | None:
    """Why an entry is not of the present checkout's world of its task, or None if it is."""
    task = entry["task"]
    here = present(task)
    made = entry["results"].get("world")
    if made is None:
        return "no world recorded (made before runs recorded one)"
    if here is None:
        return f"world {made}; task {task} has no folder in this checkout"
    evaluated = entry["evaluation_record"].get("world")
    if made != here or (evaluated is not None and evaluated != here):
        return f"world {evaluated or made}; this checkout's {task} is {here}"
    return None


def _skipped(run_dir: Path, why: str) -> str:
    """Why summary skipped a directory, said of a Hydra job that has not recorded itself."""
    if not (run_dir / RESULTS_FILE).exists() and (run_dir / ".hydra").is_dir():
        return (f"no {RESULTS_FILE} yet: the job left only Hydra's record (stopped, or still "
                "running, before its first phase)")
    return why


def own_overrides(row: dict, grid_keys) -> str:
    """A row's overrides beyond what its page already shows (the grid's keys, the experiment,
    the keys in its method's key)."""
    return " ".join(_own_parts(row, grid_keys))


def _own_parts(row: dict, grid_keys) -> list[str]:
    shown = {"experiment", *IN_METHOD_KEY, *grid_keys}
    return [o for o in row["overrides"].split() if o.split("=", 1)[0] not in shown] \
        + made_with_note(row)


def row_series(row: dict) -> str:
    """A row's label in plots (other runs): its method, evaluation, other overrides, a budget
    but the default, and its test set (the summary's row keys but the task)."""
    parts = [row["method"]] + ([row["evaluation"]] if row["evaluation"] != "-" else [])
    parts += _own_parts(row, ())
    parts += [f"budget={row['budget']}"] if row["budget"] not in ("default", "") else []
    return ", ".join(parts + [f"test set {row['test_set']}"])


def cell_series(cell: Cell) -> str:
    """A cell's line in the Table 1 form and its label in plots: the method the experiment
    makes of it, the grid values not in the method's key nor the task, its evaluation."""
    expected = cell.expected or {}
    parts = [method_label(expected.get("method", "?"))]
    parts += [f"{k}={v}" for k, v in cell.values.items()
              if k not in ("task", *IN_METHOD_KEY) and not k.startswith("eval.")]
    if expected.get("evaluation", "-") != "-":
        parts.append(expected["evaluation"])
    return ", ".join(parts)


def _fill_grid(page: Page, rows: list[dict], problems: list[tuple[str, tuple, object, str]]):
    """Lay ``rows`` and the page's runs without one (``problems``: dir, cell values, seed,
    why) into the cells of its grid; rows of no cell go to ``page.extra``."""
    keys = page.keys
    cells: dict[tuple, Cell] = {}
    for combo in itertools.product(*(page.grid[k] for k in keys)):
        values = dict(zip(keys, combo))
        cells[tuple(map(normalised, combo))] = Cell(values, expected_cell(page.name, values))
    for row in rows:
        entry = row["entries"][0]
        cell = cells.get(cell_values(entry, entry["results"].get("overrides") or [], keys))
        if cell is None:
            page.extra.append(row)
            continue
        cell.more.append(row)
    for run_dir, values, seed, why in problems:
        if values in cells:
            cells[values].problems.append((run_dir, seed, why))
    for cell in cells.values():
        want = cell.expected or {}
        own = [r for r in cell.more if r["evaluation"] == want.get("evaluation")
               and not own_overrides(r, keys)]
        test_set = f"{want.get('eval_seed')} x "
        if own:  # a real budget before a smoke test, the experiment's test set, most episodes
            cell.own = min(own, key=lambda r: (r["budget"] == "smoke",
                                               not r["test_set"].startswith(test_set),
                                               -r["episodes"]))
            cell.more.remove(cell.own)
    page.cells = list(cells.values())


def build_pages(paths: list[Path], any_world: bool = False) -> tuple[dict[str, Page], list]:
    """Read the runs under ``paths`` into pages (experiments by name, then ``other_runs``);
    returns them and the (path, why) of paths that held no run."""
    dirs, empty = find_run_dirs(paths)
    found = load_runs(dirs)
    pages: dict[str, Page] = {}
    problems: dict[str, list] = {}

    def page_of(overrides: list[str]) -> Page:
        name = experiment_of(overrides)
        if name not in pages:
            grid = sweep_grid(name) if name != OTHER_RUNS else None
            pages[name] = Page(name, grid)
        return pages[name]

    present = functools.lru_cache(maxsize=None)(world_fingerprint)
    for entry in found.entries:
        overrides = entry["results"].get("overrides") or []
        page = page_of(overrides)
        why = _world_problem(entry, present)
        if why is not None and (entry["run_dir"], why) not in page.other_world:
            page.other_world.append((entry["run_dir"], why))
            if not any_world:
                problems.setdefault(page.name, []).append(
                    (entry["run_dir"], cell_values(entry, overrides, page.keys), entry["seed"],
                     f"another world: {why}"))
        if why is not None and not any_world:
            continue
        entry["other_world"] = why
        page.entries.append(entry)
    incomplete = [(d, f"failed: {err}") for d, err in found.failed]
    incomplete += [(d, _skipped(Path(d), why)) for d, why in found.skipped]
    for run_dir, why in incomplete:
        overrides = dir_overrides(Path(run_dir))
        page = page_of(overrides)
        page.incomplete.append((run_dir, why))
        seed = _override_values(overrides).get("seed")
        problems.setdefault(page.name, []).append(
            (run_dir, cell_values(None, overrides, page.keys), seed, why))
    for page in pages.values():
        rows = summary_rows(page.entries)
        mine = {e["run_dir"] for e in page.entries}
        page.shown = [shown for shown in found.shown if shown[0] in mine]
        if page.grid is not None:
            _fill_grid(page, rows, problems.get(page.name, []))
        else:
            page.extra = rows
    order = sorted(pages, key=lambda n: (n == OTHER_RUNS, n))
    return {n: pages[n] for n in order}, empty
