"""The report's plots (PNG, matplotlib): success per task and method, the efficiency curves,
success against frames collected per stage, first failures per task.

Each plot takes the page's *items*, one per cell of its table (:mod:`srlab.tools.report`):
``task``, ``series`` (the label of its bar or line), ``row`` (the summary row measured there, or
None where the cell is not yet measured) and ``paper`` (the paper's number or None). Figures are
drawn with matplotlib's object interface (``Figure``, which renders with Agg), never pyplot,
so no display and no global state is involved. Each function writes its PNG and returns None,
or, where the items hold none of its data, writes a figure that says so and returns why.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure

from srlab.evaluation.attribution import FAILURE_KINDS

PANEL_INCHES = (3.4, 2.8)
DPI = 90
PANELS_PER_ROW = 4
MIN_WIDTH = 5.5
BAR_INCHES = 0.3
LABEL_CHARS = 60
MISSING_LABEL = "not yet measured"
PAPER_LABEL = "paper"


def _figure(panels: int) -> tuple[Figure, list]:
    """A figure of ``panels`` axes, up to ``PANELS_PER_ROW`` a row; returns it and the axes."""
    cols = min(max(panels, 1), PANELS_PER_ROW)
    rows = math.ceil(max(panels, 1) / cols)
    # (at least MIN_WIDTH wide: a title and a legend above or below one panel need it)
    fig = Figure(figsize=(max(PANEL_INCHES[0] * cols, MIN_WIDTH), PANEL_INCHES[1] * rows), dpi=DPI,
                 layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False).ravel()).tolist()
    for ax in axes[panels:]:
        ax.set_visible(False)
    return fig, axes[:max(panels, 1)]


def _colour(k: int, n: int):
    """The k-th of n colours: matplotlib's ten, or twenty (tab20) for more series."""
    return f"C{k}" if n <= 10 else colormaps["tab20"](k % 20)


def short(label: str) -> str:
    """A series label as plots show it: a run directory by its last name, at most
    ``LABEL_CHARS`` characters."""
    label = re.sub(r"(data_from=)\S*/([^/,\s]+)", r"\1\2", label)
    return label if len(label) <= LABEL_CHARS else label[:LABEL_CHARS - 1] + "\u2026"


def _legend_below(fig: Figure, handles: list, labels: list[str]) -> None:
    """The figure's legend under its axes, in as many columns as its width holds, the figure
    made taller by the legend's rows."""
    width, height = fig.get_size_inches()
    cols = max(1, min(len(labels), int(width // 3.6)))
    fig.set_size_inches(width, height + 0.18 * math.ceil(len(labels) / cols) + 0.2)
    fig.legend(handles, labels, fontsize=7, loc="outside lower center", ncols=cols)


def _no_data(path: Path, title: str, why: str) -> str:
    fig, (ax,) = _figure(1)
    ax.set_title(title, fontsize=9)
    ax.text(0.5, 0.5, f"no data:\n{why}", ha="center", va="center", wrap=True, fontsize=9,
            transform=ax.transAxes)
    ax.set_axis_off()
    fig.savefig(path)
    return why


def _tasks(items: list[dict]) -> list[str]:
    return list(dict.fromkeys(i["task"] for i in items))


def _interval(row: dict) -> tuple[float, float]:
    """The Wilson interval as (below, above) the mean, for error bars."""
    low, high = row["wilson_95"]
    return max(row["mean"] - low, 0.0), max(high - row["mean"], 0.0)


def success_bars(items: list[dict], path: Path) -> str | None:
    """Bars of mean success, grouped by task, a colour per series, the 95% Wilson interval as
    error bars and the paper's number as a red tick; a cell not yet measured is an ``x``."""
    title = "success per task and method (95% Wilson interval)"
    if not any(i["row"] is not None for i in items):
        return _no_data(path, title, "no cell is measured yet")
    tasks, series = _tasks(items), list(dict.fromkeys(i["series"] for i in items))
    fig, (ax,) = _figure(1)
    bars = len(items) + len(tasks)  # (a bar's width between tasks)
    fig.set_size_inches(max(MIN_WIDTH, BAR_INCHES * bars + 1.0), PANEL_INCHES[1])
    handles: dict[str, object] = {}
    x, centres = 0, []
    for task in tasks:
        here = sorted((i for i in items if i["task"] == task),
                      key=lambda i: series.index(i["series"]))
        centres.append(x + (len(here) - 1) / 2)
        for i in here:
            if i["row"] is None:
                handles[MISSING_LABEL] = ax.plot([x], [0.02], marker="x", color="grey",
                                                 linestyle="none")[0]
            else:
                low, high = _interval(i["row"])
                k = series.index(i["series"])
                handles[i["series"]] = ax.bar([x], [i["row"]["mean"]], 0.8,
                                              color=_colour(k, len(series)),
                                              yerr=[[low], [high]], capsize=2)
            if i["paper"] is not None:
                handles[PAPER_LABEL] = ax.plot([x], [i["paper"]], marker="_", markersize=12,
                                               markeredgewidth=2, color="red",
                                               linestyle="none")[0]
            x += 1
        x += 1
    ax.set_xticks(centres, tasks, fontsize=8)
    ax.set_xlim(-1, x - 1)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("success rate")
    ax.set_title(title, fontsize=9)
    order = [s for s in series if s in handles] + [k for k in (PAPER_LABEL, MISSING_LABEL)
                                                   if k in handles]
    _legend_below(fig, [handles[k] for k in order], [short(k) for k in order])
    fig.savefig(path)
    return None


def _mean_of(row: dict, value) -> float | None:
    """The mean of ``value(entry)`` over the row's entries, or None if any lacks it."""
    values = [value(e) for e in row["entries"]]
    return None if not values or any(v is None for v in values) else float(np.mean(values))


def _effort(entry: dict) -> dict | None:
    """The human-effort record of an entry's evaluation (else of its run; Method.effort)."""
    return entry["evaluation_record"].get("effort") or entry["results"].get("effort")


def operator_seconds(entry: dict) -> float | None:
    """A person's seconds for the run: demonstrating and watching over exploration."""
    effort = _effort(entry)
    if not effort:
        return None
    return (float(effort.get("operator_demo_s", 0.0))
            + float(effort.get("supervised_exploration_s", 0.0)))


def datapoints(entry: dict) -> float | None:
    """The datapoints the run trained on."""
    effort = _effort(entry)
    return None if not effort or effort.get("datapoints") is None else float(effort["datapoints"])


def demonstrations(entry: dict) -> float | None:
    """The operator's demonstrations the run took."""
    effort = _effort(entry)
    return None if not effort else effort.get("demonstrations")


def frames_per_stage(entry: dict) -> float | None:
    """The mean over stages of the frames the run collected for each."""
    sizes = entry["results"].get("dataset_size_per_stage") or {}
    return float(np.mean(list(sizes.values()))) if sizes else None


def _curves(items: list[dict], path: Path, title: str, xlabel: str, x_of, line_of,
            label_of=None) -> str | None:
    """Success (y, with Wilson intervals) against ``x_of(entry)`` averaged over a row's runs,
    a panel per task, a line per ``line_of(item)``, points sorted by x; ``label_of(row)``
    annotates each point. Only clean evaluations (no perturbation, no test-time change)."""
    points: dict[str, dict[str, list]] = {}
    for i in items:
        row = i["row"]
        if row is None or row["evaluation"] != "-":
            continue
        x = _mean_of(row, x_of)
        line = line_of(i)
        if x is None or line is None:
            continue
        points.setdefault(i["task"], {}).setdefault(line, []).append((x, row))
    if not points:
        return _no_data(path, title, f"no measured cell records {xlabel}")
    tasks = [t for t in _tasks(items) if t in points]
    fig, axes = _figure(len(tasks))
    lines = list(dict.fromkeys(line for t in tasks for line in points[t]))
    handles = {}
    for ax, task in zip(axes, tasks):
        for line, pts in points[task].items():
            pts.sort(key=lambda p: p[0])
            xs = [p[0] for p in pts]
            ys = [p[1]["mean"] for p in pts]
            err = np.array([_interval(p[1]) for p in pts]).T
            handles[line] = ax.errorbar(xs, ys, yerr=err, marker="o", capsize=2,
                                        color=_colour(lines.index(line), len(lines)))
            for x, row in pts if label_of else ():
                ax.annotate(label_of(row), (x, row["mean"]), fontsize=7,
                            textcoords="offset points", xytext=(3, 3))
        ax.set_title(task, fontsize=9)
        ax.set_ylim(0, 1.05)
        ax.set_xlabel(xlabel, fontsize=8)
        ax.set_ylabel("success rate", fontsize=8)
    fig.suptitle(title, fontsize=10)
    _legend_below(fig, [handles[k] for k in lines], [short(k) for k in lines])
    fig.savefig(path)
    return None


def method_family(item: dict) -> str:
    """The line an item belongs to on an efficiency curve: its series without the number of
    demos (``bc_20`` and ``bc_1`` are one line, ``bc``)."""
    return re.sub(r"_\d+(?=$|,)", "", item["series"])


def _demos_label(row: dict) -> str:
    demos = _mean_of(row, demonstrations)
    return "" if demos is None else f"{demos:g} demo{'s' if demos != 1 else ''}"


def efficiency_operator_time(items: list[dict], path: Path) -> str | None:
    """Success against a person's seconds (demos and supervised exploration), a line per
    method, a point per number of demos."""
    return _curves(items, path, "success against the operator's time", "operator time (s)",
                   operator_seconds, method_family, _demos_label)


def efficiency_datapoints(items: list[dict], path: Path) -> str | None:
    """Success against the datapoints trained on, a line per method, a point per number of
    demos."""
    return _curves(items, path, "success against datapoints trained on", "datapoints",
                   datapoints, method_family, _demos_label)


# Overrides that change how much a collector collects: points along one line of the frames plot.
COLLECTION_SIZE = ("collector.", "budget=")


def collector_line(item: dict) -> str | None:
    """The line an item belongs to on the frames plot: its series (a Self-Replay method is
    named by its collector) without what sets the collection's size; None for a method that
    collects nothing."""
    if not item["row"]["entries"][0]["results"].get("dataset_size_per_stage"):
        return None
    return ", ".join(p for p in item["series"].split(", ") if not p.startswith(COLLECTION_SIZE))


def success_against_frames(items: list[dict], path: Path) -> str | None:
    """Success against the frames collected per stage, a line per collector."""
    return _curves(items, path, "success against frames collected per stage",
                   "frames per stage", frames_per_stage, collector_line)


def failure_attribution(items: list[dict], path: Path) -> str | None:
    """A horizontal stacked bar per task and series: the fraction of its episodes that
    succeeded and that each kind of first failure ended (srlab/evaluation/attribution.py)."""
    title = "how episodes ended: success or the first failure (fraction)"
    measured = [i for i in items if i["row"] is not None and i["row"]["first_failures"] is not None]
    if not measured:
        return _no_data(path, title, "no measured cell attributes its failures")
    tasks = _tasks(measured)
    measured.sort(key=lambda i: tasks.index(i["task"]))  # (stable: series order kept)
    fig, (ax,) = _figure(1)
    fig.set_size_inches(max(MIN_WIDTH, 8.0), BAR_INCHES * len(measured) + 1.2)
    parts = ("success", *FAILURE_KINDS, "unattributed")
    handles = {}
    for y, i in enumerate(measured):
        row = i["row"]
        counts = {k: sum(row["first_failures"].get(k, {}).values()) for k in FAILURE_KINDS}
        counts["success"] = row["successes"]
        counts["unattributed"] = row["episodes"] - row["successes"] - sum(
            counts[k] for k in FAILURE_KINDS)
        left = 0.0
        for k, part in enumerate(parts):
            share = counts[part] / row["episodes"] if row["episodes"] else 0.0
            if share > 0:
                handles[part] = ax.barh([y], [share], 0.7, left=left,
                                        color=_colour(k, len(parts)))
                left += share
    ax.set_yticks(range(len(measured)), [short(f"{i['task']}: {i['series']}") for i in measured],
                  fontsize=7)
    ax.invert_yaxis()
    ax.set_xlim(0, 1.0)
    ax.set_title(title, fontsize=9)
    order = [p for p in parts if p in handles]
    _legend_below(fig, [handles[p] for p in order], [p.replace("_", " ") for p in order])
    fig.savefig(path)
    return None


# file stem, heading, function: the plots every page has, in order.
PLOTS = (
    ("success", "Success per task and method", success_bars),
    ("efficiency_operator_time", "Success against the operator's time", efficiency_operator_time),
    ("efficiency_datapoints", "Success against datapoints trained on", efficiency_datapoints),
    ("success_against_frames", "Success against frames collected per stage",
     success_against_frames),
    ("failures", "First failures per task", failure_attribution),
)
