"""One table across finished runs: success over seeds per task and collector.

    python -m srlab.summary outputs/cup/* outputs/stack/*

Reads each run directory's ``results.json``; groups by (task, collector, network, budget) and
prints, per group, the seeds, each seed's success rate, their mean and standard deviation, a 95%
Wilson interval over all the group's episodes, and the paper's number where there is one.
"""

from __future__ import annotations

import argparse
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


def summary_rows(runs: list[dict]) -> list[dict]:
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for r in runs:
        groups[(r["task"], r["collector"], r.get("network"), r.get("budget"))].append(r)
    rows = []
    for (task, collector, network, budget), members in sorted(groups.items()):
        members.sort(key=lambda r: r["seed"])
        rates = np.array([r["success_rate"] for r in members])
        successes = sum(r["successes"] for r in members)
        episodes = sum(r["episodes"] for r in members)
        rows.append({
            "task": task, "collector": collector, "network": network, "budget": budget,
            "seeds": [r["seed"] for r in members], "rates": rates.tolist(),
            "mean": float(rates.mean()), "std": float(rates.std()),
            "wilson_95": wilson_interval(successes, episodes), "episodes": episodes,
            "paper": paper_success(collector, task)})
    return rows


def markdown(rows: list[dict]) -> str:
    lines = ["| task | collector | network | budget | seeds | success per seed | mean | std | "
             "95% CI (all episodes) | paper |", "|---|---|---|---|---|---|---:|---:|---|---:|"]
    for r in rows:
        per_seed = ", ".join(f"{x:.2f}" for x in r["rates"])
        low, high = r["wilson_95"]
        paper = "-" if r["paper"] is None else f"{r['paper']:.2f}"
        lines.append(f"| {r['task']} | {r['collector']} | {r['network']} | {r['budget']} | "
                     f"{', '.join(map(str, r['seeds']))} | {per_seed} | {r['mean']:.2f} | "
                     f"{r['std']:.2f} | [{low:.2f}, {high:.2f}] | {paper} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dirs", nargs="+", type=Path)
    print(markdown(summary_rows(load_runs(parser.parse_args().run_dirs))))


if __name__ == "__main__":
    main()
