"""One table across finished runs: success over seeds per group of runs.

    python -m srlab.summary outputs/cup/* outputs/stack/* [--out DIR]

Reads each run directory's ``results.json``. Runs are grouped by task, collector, network,
head and budget, and by every other command-line override except ``seed`` (so a sweep over
``network.shuffle_others=0,0.8`` gives one row per value). Per group: the seeds, each seed's
success rate, their mean and standard deviation, a 95% Wilson interval over all the group's
episodes, and the paper's number where there is one. ``--out DIR`` also writes
``summary.md`` and ``summary.csv`` there (the multirun callback does this for every sweep).
"""

from __future__ import annotations

import argparse
import csv
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from srlab.paper import paper_success
from srlab.results import wilson_interval


def load_runs(run_dirs: list[Path]) -> list[dict]:
    runs = []
    for d in run_dirs:
        path = Path(d) / "results.json"
        if not path.is_file():
            raise SystemExit(f"srlab: error: {path}: no results.json")
        result = json.loads(path.read_text())
        if "success_rate" in result and result.get("method") != "oracle":
            runs.append(result)
    return runs


# Overrides that are columns of their own (or the seeds being averaged), not a group label.
_COLUMNS = ("task", "collector", "network", "head", "budget", "seed", "logger", "phase")


def other_overrides(run: dict) -> str:
    """The run's command-line overrides that are not table columns, as one label."""
    keep = []
    for o in run.get("overrides", []):
        key = o.split("=", 1)[0].lstrip("+~")
        if key not in _COLUMNS and not key.startswith("hydra"):
            keep.append(o)
    return " ".join(sorted(keep))


def summary_rows(runs: list[dict]) -> list[dict]:
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for r in runs:
        key = (r["task"], r["collector"], r.get("network") or "", r.get("head") or "velocity",
               r.get("budget") or "", other_overrides(r))
        groups[key].append(r)
    rows = []
    for (task, collector, network, head, budget, other), members in sorted(groups.items()):
        members.sort(key=lambda r: r["seed"])
        rates = np.array([r["success_rate"] for r in members])
        successes = sum(r["successes"] for r in members)
        episodes = sum(r["episodes"] for r in members)
        frames = [r.get("collection", {}).get("frames") for r in members]
        rows.append({
            "task": task, "collector": collector, "network": network, "head": head,
            "budget": budget, "overrides": other, "seeds": [r["seed"] for r in members],
            "rates": rates.tolist(), "mean": float(rates.mean()), "std": float(rates.std()),
            "wilson_95": wilson_interval(successes, episodes), "episodes": episodes,
            "mean_frames": float(np.mean(frames)) if all(f is not None for f in frames) else None,
            "paper": paper_success(collector, task)})
    return rows


def markdown(rows: list[dict]) -> str:
    lines = ["| task | collector | network | head | budget | overrides | seeds | success per "
             "seed | mean | std | 95% CI (all episodes) | frames | paper |",
             "|---|---|---|---|---|---|---|---|---:|---:|---|---:|---:|"]
    for r in rows:
        per_seed = ", ".join(f"{x:.2f}" for x in r["rates"])
        low, high = r["wilson_95"]
        paper = "-" if r["paper"] is None else f"{r['paper']:.2f}"
        frames = "-" if r["mean_frames"] is None else f"{r['mean_frames']:.0f}"
        lines.append(f"| {r['task']} | {r['collector']} | {r['network']} | {r['head']} | "
                     f"{r['budget']} | {r['overrides'] or '-'} | "
                     f"{', '.join(map(str, r['seeds']))} | {per_seed} | {r['mean']:.2f} | "
                     f"{r['std']:.2f} | [{low:.2f}, {high:.2f}] | {frames} | {paper} |")
    return "\n".join(lines)


def write_csv(rows: list[dict], path: Path) -> None:
    fields = ["task", "collector", "network", "head", "budget", "overrides", "seeds", "rates",
              "mean", "std", "ci_low", "ci_high", "episodes", "mean_frames", "paper"]
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        for r in rows:
            writer.writerow({**{k: r[k] for k in fields if k in r},
                             "seeds": " ".join(map(str, r["seeds"])),
                             "rates": " ".join(f"{x:.4f}" for x in r["rates"]),
                             "ci_low": r["wilson_95"][0], "ci_high": r["wilson_95"][1]})


def write_summary(run_dirs: list[Path], out_dir: Path) -> str:
    """Write ``summary.md`` and ``summary.csv`` for ``run_dirs`` into ``out_dir``; returns
    the markdown table."""
    rows = summary_rows(load_runs(run_dirs))
    table = markdown(rows)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "summary.md").write_text(table + "\n")
    write_csv(rows, out_dir / "summary.csv")
    return table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dirs", nargs="+", type=Path)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    if args.out is not None:
        print(write_summary(args.run_dirs, args.out))
    else:
        print(markdown(summary_rows(load_runs(args.run_dirs))))


if __name__ == "__main__":
    main()
