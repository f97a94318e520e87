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
from matplotlib.figure import Figure

from srlab.evaluation.attribution import FAILURE_KINDS

PANEL_INCHES = (3.4, 2.8)
DPI = 90
PANELS_PER_ROW = 4
MIN_WIDTH = 5.5
LEGEND_WIDTH = 2.5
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
    """Bars of mean success per task (x) and series (colour), the 95% Wilson interval as error
    bars and the paper's number as a black tick; a cell not yet measured is an ``x`` at 0."""
    title = "success per task and method (95% Wilson interval)"
    if not any(i["row"] is not None for i in items):
        return _no_data(path, title, "no cell is measured yet")
    tasks, series = _tasks(items), list(dict.fromkeys(i["series"] for i in items))
    fig, (ax,) = _figure(1)
    # (about a third of an inch a bar, and room for the legend beside the axes)
    fig.set_size_inches(max(MIN_WIDTH, 0.35 * len(tasks) * len(series) + 1.5) + LEGEND_WIDTH,
                        PANEL_INCHES[1] + 0.4)
    width = 0.8 / max(len(series), 1)
    labelled = set()
    for k, name in enumerate(series):
        for i in (i for i in items if i["series"] == name):
            x = tasks.index(i["task"]) - 0.4 + (k + 0.5) * width
            if i["row"] is None:
                ax.plot([x], [0.02], marker="x", color="grey", linestyle="none",
                        label=None if MISSING_LABEL in labelled else MISSING_LABEL)
                labelled.add(MISSING_LABEL)
            else:
                low, high = _interval(i["row"])
                ax.bar([x], [i["row"]["mean"]], width, color=f"C{k}", yerr=[[low], [high]],
                       capsize=2, label=None if name in labelled else name)
                labelled.add(name)
            if i["paper"] is not None:
                ax.plot([x], [i["paper"]], marker="_", markersize=14, markeredgewidth=2,
                        color="red", linestyle="none",
                        label=None if PAPER_LABEL in labelled else PAPER_LABEL)
                labelled.add(PAPER_LABEL)
    ax.set_xticks(range(len(tasks)), tasks, fontsize=8)
    ax.set_xlim(-0.6, max(len(tasks), 2) - 0.4)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("success rate")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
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
    for ax, task in zip(axes, tasks):
        for line, pts in points[task].items():
            pts.sort(key=lambda p: p[0])
            xs = [p[0] for p in pts]
            ys = [p[1]["mean"] for p in pts]
            err = np.array([_interval(p[1]) for p in pts]).T
            ax.errorbar(xs, ys, yerr=err, marker="o", capsize=2, label=line,
                        color=f"C{lines.index(line)}")
            for x, row in pts if label_of else ():
                ax.annotate(label_of(row), (x, row["mean"]), fontsize=7,
                            textcoords="offset points", xytext=(3, 3))
        ax.set_title(task, fontsize=9)
        ax.set_ylim(0, 1.05)
        ax.set_xlabel(xlabel, fontsize=8)
        ax.set_ylabel("success rate", fontsize=8)
        ax.legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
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
    """Per task, a stacked bar per series: the fraction of its episodes that succeeded and
    that each kind of first failure ended (srlab/evaluation/attribution.py)."""
    title = "how episodes ended: success or the first failure (fraction)"
    measured = [i for i in items if i["row"] is not None and i["row"]["first_failures"] is not None]
    if not measured:
        return _no_data(path, title, "no measured cell attributes its failures")
    tasks = _tasks(measured)
    fig, axes = _figure(len(tasks))
    parts = ("success", *FAILURE_KINDS, "unattributed")
    drawn = set()
    for ax, task in zip(axes, tasks):
        here = [i for i in measured if i["task"] == task]
        for x, i in enumerate(here):
            row = i["row"]
            counts = {k: sum(row["first_failures"].get(k, {}).values()) for k in FAILURE_KINDS}
            counts["success"] = row["successes"]
            counts["unattributed"] = row["episodes"] - row["successes"] - sum(
                counts[k] for k in FAILURE_KINDS)
            bottom = 0.0
            for k, part in enumerate(parts):
                share = counts[part] / row["episodes"] if row["episodes"] else 0.0
                if share > 0:
                    ax.bar([x], [share], 0.7, bottom=bottom, color=f"C{k}",
                           label=part.replace("_", " ") if part not in drawn else None)
                    drawn.add(part)
                    bottom += share
        ax.set_xticks(range(len(here)), [i["series"] for i in here], fontsize=7, rotation=20)
        ax.set_xlim(-0.6, max(len(here), 3) - 0.4)  # (a lone bar as narrow as one of three)
        ax.set_ylim(0, 1.0)
        ax.set_title(task, fontsize=9)
    fig.legend(fontsize=7, loc="outside lower center", ncols=3)
    fig.suptitle(title, fontsize=10)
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
