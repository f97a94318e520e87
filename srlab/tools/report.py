"""The report: a markdown page per experiment with its tables and plots, from run or sweep dirs.

    python -m srlab.report outputs/experiments/self_replay_table/<date> [more dirs] --out DIR
                           [--any-world]

A run of an experiment's sweep names it in its overrides (``experiment=<name>``). The sweep's
params in ``conf/experiment/<name>.yaml`` give the cells its table should have: every
combination of the params but ``seed``, each over the listed seeds. Per experiment
``<name>.md`` holds

- the table: a row per cell (its params, method, evaluation, each seed's success, mean, std,
  95% Wilson interval over all episodes, the paper's number, notes). A cell with no measurement
  says ``not yet measured`` and why (no run, failed, not evaluated yet, another world); a cell
  short of seeds names the missing ones. Other measurements of a cell's runs (a re-evaluation
  with other test-time settings, extra overrides) follow it as rows of their own.
- where the params include the task, the table in the paper's Table 1 form (a line per
  method, a column per task), and the first failures per row;
- the plots (:mod:`srlab.tools.report_plots`) under ``<name>/``; a plot whose data the runs lack
  is still written and says so, and the page says so under it;
- the runs not mixed in: another world version of the task (``world`` in results.json,
  :mod:`srlab.sim.world`; runs made before it was recorded have none), or incomplete (failed,
  not evaluated yet, no results.json). ``--any-world`` mixes the other worlds' in, marked.

Runs of no experiment go to ``other_runs.md``, in rows as :mod:`srlab.evaluation.summary`
groups them. ``README.md`` links the pages and repeats each Table 1 form.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from srlab.evaluation.summary import (
    attribution_markdown, fraction, markdown, method_label, stats_cells,
)
from srlab.tools.report_cells import (
    IN_METHOD_KEY, MISSING, OTHER_RUNS, Cell, Page, build_pages, cell_series, cell_values,
    normalised, own_overrides, row_series,
)
from srlab.tools.report_plots import PLOTS

SMOKE_NOTE = "smoke budget: a pipeline test, not a measurement"


# -- markdown ---------------------------------------------------------------------------------
def _notes(row: dict | None, cell: Cell | None, grid: dict | None) -> str:
    """A table row's notes: the seeds it lacks and why (those with no run at all together), a
    smoke budget, runs of another world mixed in."""
    notes, no_run = [], []
    if cell is not None:
        have = {normalised(s) for s in (row["seeds"] if row else [])}
        # (a grid without seeds expects one run of any seed)
        for seed in (grid or {}).get("seed") or ([] if row else [None]):
            if normalised(seed) in have:
                continue
            why = [w for _, s, w in cell.problems
                   if seed is None or normalised(s) == normalised(seed)]
            if not why:
                no_run.append(seed)
            else:
                notes.append(("" if seed is None else f"seed {seed}: ") + "; ".join(why))
    if no_run:
        seeds = [s for s in no_run if s is not None]
        notes.insert(0, (f"seed{'s' * (len(seeds) > 1)} {', '.join(seeds)}: " if seeds else "")
                     + "no run")
    if row and row["budget"] == "smoke":
        notes.append(SMOKE_NOTE)
    others = sum(e.get("other_world") is not None for e in (row or {}).get("entries", []))
    if others:
        notes.append(f"{others} run(s) from another world (--any-world)")
    return "; ".join(notes) or "-"


def experiment_table(page: Page) -> str:
    """The experiment's table: a row per cell (``not yet measured`` where none is), each
    cell's further rows after it, then the rows outside its grid."""
    keys = page.keys
    # (where the grid names the method, its columns say it already)
    show_method = not set(keys) & set(IN_METHOD_KEY)
    head = keys + ["method"] * show_method + [
        "evaluation", "budget", "overrides", "test set", "seeds", "success per seed", "mean",
        "std", "95% CI (all episodes)", "paper", "notes"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]

    def line(values: dict, row: dict | None, paper, notes: str, expected: dict | None = None):
        if row is None:  # a cell not yet measured: what the experiment would run there
            expected = expected or {}
            fields = [method_label(expected.get("method", "?")), expected.get("evaluation", "?"),
                      "-", "-", "-", "-", MISSING, MISSING, "-", "-"]
        else:
            fields = [row["method"], row["evaluation"], row["budget"],
                      own_overrides(row, keys) or "-", row["test_set"], *stats_cells(row)]
        cells = ([values.get(k, "?") for k in keys] + fields[0 if show_method else 1:]
                 + [fraction(paper), notes])
        lines.append("| " + " | ".join(map(str, cells)) + " |")

    for cell in page.cells:
        line(cell.values, cell.own, (cell.expected or {}).get("paper"),
             _notes(cell.own, cell, page.grid), cell.expected)
        for row in cell.more:
            line(cell.values, row, row["paper"], _notes(row, None, None))
    for row in page.extra:
        entry = row["entries"][0]
        got = cell_values(entry, entry["results"].get("overrides") or [], keys)
        line({k: f"{v} (outside the grid)" for k, v in zip(keys, got)}, row, row["paper"],
             _notes(row, None, None))
    return "\n".join(lines)


def table_one(page: Page) -> str:
    """The table in the paper's Table 1 form: a line per method (the grid's other values), a
    column per task, each ``ours (paper)``; ``""`` where the grid has no task."""
    if page.grid is None or "task" not in page.grid:
        return ""
    tasks = page.grid["task"]
    lines: dict[str, dict[str, str]] = {}
    for cell in page.cells:
        label = cell_series(cell)
        ours = MISSING if cell.own is None else f"{cell.own['mean']:.2f}"
        paper = (cell.expected or {}).get("paper")
        lines.setdefault(label, {})[cell.values["task"]] = \
            ours + ("" if paper is None else f" ({paper:.2f})")
    out = ["| method | " + " | ".join(tasks) + " |", "|---|" + "---:|" * len(tasks)]
    out += [f"| {label} | " + " | ".join(by_task.get(t, MISSING) for t in tasks) + " |"
            for label, by_task in lines.items()]
    return "\n".join(out)


def plot_items(page: Page) -> list[dict]:
    """The page's plotted cells (:mod:`srlab.tools.report_plots`): an experiment's own row of
    each cell (or the missing cell), or every row of the other runs."""
    if page.grid is None:
        return [{"task": r["task"], "series": row_series(r), "row": r, "paper": r["paper"]}
                for r in page.extra]
    return [{"task": c.values.get("task") or (c.expected or {}).get("task", "?"),
             "series": cell_series(c), "row": c.own,
             "paper": (c.expected or {}).get("paper")} for c in page.cells]


def _listing(title: str, items: list[tuple[str, str]]) -> list[str]:
    return [f"### {title}", ""] + ([f"- {d}: {why}" for d, why in items] or ["(none)"]) + [""]


def write_page(page: Page, out: Path, any_world: bool) -> str:
    """Write ``out/<page>.md`` and its plots under ``out/<page>/``; returns the markdown."""
    (out / page.name).mkdir(parents=True, exist_ok=True)
    if page.grid is not None:
        measured = sum(c.own is not None for c in page.cells)
        sweep = "; ".join(f"{k}: {', '.join(v)}" for k, v in page.grid.items())
        text = [f"# Experiment {page.name}", "",
                f"Sweep (conf/experiment/{page.name}.yaml): {sweep}. Cells measured: "
                f"{measured} of {len(page.cells)}.", "", "## Table", "", experiment_table(page)]
        if table_one(page):
            text += ["", "## Table 1 form (ours (paper))", "", table_one(page)]
    else:
        text = [f"# {'Other runs' if page.name == OTHER_RUNS else f'Experiment {page.name}'}", "",
                "Runs of no experiment sweep, grouped as `python -m srlab.evaluation.summary` "
                "does." if page.name == OTHER_RUNS else
                f"No conf/experiment/{page.name}.yaml in this checkout: no grid of cells.",
                "", "## Table", "", markdown(page.extra) if page.extra else
                "(no evaluated run" + (" of this checkout's worlds: see the runs not mixed in"
                                       if page.other_world else "") + ")"]
    rows = [c.own for c in page.cells if c.own] + [r for c in page.cells for r in c.more]
    keys = page.keys
    failures = attribution_markdown([{**r, "overrides": own_overrides(r, keys), "made_with": ""}
                                     for r in rows + page.extra])
    text += ["", "## First failures (episodes; per stage s<j>)", "", failures or "(none recorded)",
             "", "## Plots", ""]
    items = plot_items(page)
    for stem, heading, plot in PLOTS:
        why = plot(items, out / page.name / f"{stem}.png")
        text += [f"### {heading}", "", f"![{heading}]({page.name}/{stem}.png)", ""]
        if why:
            text += [f"(no data: {why})", ""]
    text += ["## Runs not mixed in", ""]
    text += _listing("Mixed in from another world version of the task (--any-world)"
                     if any_world else "From another world version of the task",
                     page.other_world)
    text += _listing("Incomplete (failed, not evaluated yet, not a run yet)", page.incomplete)
    text += ["## Records behind the numbers", ""]
    text += [f"- {d}: {rec} ({why})" for d, rec, why in page.shown] or ["(none)"]
    body = "\n".join(text) + "\n"
    (out / f"{page.name}.md").write_text(body)
    return body


def write_report(paths: list[Path], out: Path, any_world: bool = False) -> dict[str, Page]:
    """Build the report of the runs under ``paths`` into ``out`` (a page per experiment, the
    other runs, ``README.md``); returns the pages."""
    pages, empty = build_pages(paths, any_world)
    out.mkdir(parents=True, exist_ok=True)
    index = ["# Report", "", "Generated (do not edit by hand): `python -m srlab.report "
             + " ".join(map(str, paths)) + (" --any-world" if any_world else "")
             + f" --out {out}`", "",
             "| page | cells measured | runs shown | from another world | incomplete |",
             "|---|---:|---:|---:|---:|"]
    tables = []
    for page in pages.values():
        write_page(page, out, any_world)
        measured = (f"{sum(c.own is not None for c in page.cells)} of {len(page.cells)}"
                    if page.grid is not None else "-")
        index.append(f"| [{page.name}]({page.name}.md) | {measured} | "
                     f"{len({e['run_dir'] for e in page.entries})} | "
                     f"{len(page.other_world)} | {len(page.incomplete)} |")
        if table_one(page):
            tables += ["", f"## {page.name} (ours (paper))", "", table_one(page)]
    index += tables
    if empty:
        index += ["", "## Paths with no run", ""] + [f"- {p}: {why}" for p, why in empty]
    (out / "README.md").write_text("\n".join(index) + "\n")
    return pages


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dirs", nargs="+", type=Path, help="run or sweep directories")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--any-world", action="store_true",
                        help="mix in runs of another world version of their task (marked)")
    args = parser.parse_args(argv)
    pages = write_report(args.dirs, args.out, args.any_world)
    if not pages:
        print(f"srlab: error: no run directory among {len(args.dirs)} paths given",
              file=sys.stderr)
        raise SystemExit(2)
    print(f"report: {args.out / 'README.md'} ({', '.join(f'{n}.md' for n in pages)})")
