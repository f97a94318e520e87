"""One table across finished runs: success over seeds per group of runs and evaluations.

    python -m srlab.evaluation.summary outputs/cup/* outputs/stack/* [--out DIR]

Reads each run directory's ``results.json`` (what the run is) and every evaluation record
under its ``evals/`` (what was measured; a run from before evaluation records counts its
``results.json`` as one). Rows group runs by task, method, network, head and budget, by every
other command-line override of the run except ``seed`` (so a sweep over
``network.shuffle_others=0,0.8`` gives one row per value), and by the evaluation: its
perturbations and every controller setting that is not the present default, whatever the
default was when the run was made (``evaluation``: :mod:`srlab.evaluation.labels`), and its
test set (``eval.seed`` x episodes). A run made with a setting its command did not give and the
present defaults give differently (a default changed since) is a row of its own, its overrides
cell naming those settings ("made with ..."; :func:`srlab.evaluation.labels.made_with`): it
is not mixed in with runs of the present defaults. Per row: the seeds, each seed's success
rate, their mean and standard deviation, a 95% Wilson interval over all the row's episodes,
and the paper's number where there is one.

Where a run holds several evaluations with the same settings, the latest is shown; the notes
under the table name the record behind every number, and list the directories that were
skipped (not yet evaluated, not a run) or whose job failed, with its error. ``--out DIR`` also
writes ``summary.md`` and ``summary.csv`` there (the multirun callback does this for every
sweep).
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from srlab.evaluation.attribution import FAILURE_KINDS, failure_counts
from srlab.evaluation.labels import OLD_HEAD, evaluation_label, made_with_label, made_with_note
from srlab.evaluation.paper import paper_success
from srlab.evaluation.results import (
    ERROR_FILE, EVALS_DIR, RESULTS_FILE, RecordError, eval_records, read_json, read_results,
    wilson_interval,
)

# Overrides that are columns of their own (or the seeds being averaged), not a group label.
_COLUMNS = ("task", "collector", "network", "head", "budget", "seed", "logger", "phase")


@dataclass
class Collection:
    """What :func:`load_runs` found: one entry per evaluation shown, and what was not shown."""

    entries: list[dict] = field(default_factory=list)
    shown: list[tuple[str, str, str]] = field(default_factory=list)  # run, record, why
    hidden: list[tuple[str, str]] = field(default_factory=list)  # run, record superseded
    skipped: list[tuple[str, str]] = field(default_factory=list)  # dir, why
    failed: list[tuple[str, str]] = field(default_factory=list)  # dir, error


def other_overrides(run: dict) -> str:
    """The run's command-line overrides that are not table columns, as one label."""
    keep = []
    for o in run.get("overrides", []) or []:
        key = o.split("=", 1)[0].lstrip("+~")
        if key not in _COLUMNS and not key.startswith(("hydra", "eval.")):
            keep.append(o)
    return " ".join(sorted(keep))


def method_key(run: dict) -> str:
    """A run's method as results.json names it (runs from before the method group: Self-Replay
    with their collector)."""
    return run.get("method") or f"self_replay_{run.get('collector', '?')}"


def method_label(key: str) -> str:
    """How tables show a method: Self-Replay by its collector (active, random), as the paper."""
    return key.removeprefix("self_replay_")


def _legacy_record(results: dict) -> dict:
    """A run from before evaluation records: its results.json holds its one evaluation."""
    return {**{k: results.get(k) for k in ("episodes", "successes", "success_rate", "eval_seed",
                                           "perturbations", "per_episode")},
            "kind": "oracle" if results.get("method") == "oracle" else "eval",
            "id": RESULTS_FILE, "created": ""}


def _first_failures(record: dict) -> dict | None:
    if "first_failures" in record:
        return record["first_failures"]
    episodes = record.get("per_episode") or []
    if episodes and all("first_failure" in e for e in episodes):
        return failure_counts(episodes)
    return None  # (an evaluation from before failures were attributed)


# The largest yaw (deg) any stage of an episode had to turn through where its reach began:
# (label, from, below).
TURN_BINS = (("0-45", 0, 45), ("45-90", 45, 90), ("90-180", 90, 181))


def _turns(record: dict) -> dict | None:
    """{bin label: [successes, episodes]} by the episode's largest start turn, or None for an
    evaluation from before the turns were recorded."""
    episodes = record.get("per_episode") or []
    if not episodes or not all("start_turn_deg" in e for e in episodes):
        return None
    out = {label: [0, 0] for label, _, _ in TURN_BINS}
    for e in episodes:
        turn = max(abs(t) for t in e["start_turn_deg"])
        cell = out[next(label for label, lo, hi in TURN_BINS if lo <= turn < hi)]
        cell[0] += bool(e["success"])
        cell[1] += 1
    return out


def load_runs(run_dirs: list[Path]) -> Collection:
    """Read every directory of ``run_dirs``; returns a :class:`Collection` with one entry per
    evaluation shown (its grouping keys and numbers, and under ``results`` and ``evaluation``
    the run's results.json and the evaluation record themselves) and the directories that
    were failed, skipped or superseded."""
    found = Collection()
    for d in map(Path, run_dirs):
        if (d / ERROR_FILE).is_file():
            try:
                found.failed.append((str(d), read_json(d / ERROR_FILE).get("error", "?")))
            except RecordError as err:
                found.failed.append((str(d), str(err)))
            continue
        if not (d / RESULTS_FILE).is_file():
            found.skipped.append((str(d), f"no {RESULTS_FILE}: not a run directory"))
            continue
        try:
            run = read_results(d)
            records = eval_records(d)
        except RecordError as err:
            found.skipped.append((str(d), str(err)))
            continue
        if not records and "success_rate" in run:
            records = [_legacy_record(run)]
        if not records:
            done = [k for k in ("demo", "collection", "training") if k in run]
            found.skipped.append((str(d), f"not evaluated yet (has: {', '.join(done) or 'nothing'})"))
            continue
        made = made_with_label(run)
        latest: dict[tuple, dict] = {}
        for record in records:  # oldest first: a later one with the same settings wins
            key = (record.get("kind"), evaluation_label(record, run), record.get("eval_seed"),
                   record.get("episodes"))
            if key in latest:
                found.hidden.append((str(d), latest[key]["id"]))
            latest[key] = record
        for (_, label, _, _), record in latest.items():
            method = "oracle" if record.get("kind") == "oracle" else method_key(run)
            found.entries.append({
                "task": run.get("task"), "method": method,
                "network": (run.get("network") or "") if method != "oracle" else "-",
                "head": (run.get("head") or OLD_HEAD) if method != "oracle" else "-",
                "budget": run.get("budget") or "", "overrides": other_overrides(run),
                "made_with": made, "evaluation": label, "eval_seed": record.get("eval_seed"),
                "episodes": record["episodes"], "successes": record["successes"],
                "success_rate": record["success_rate"], "seed": run.get("seed"),
                "frames": (run.get("collection") or {}).get("frames"),
                "stages": len((run.get("demo") or {}).get("bottleneck_poses") or []) or None,
                "first_failures": _first_failures(record), "turns": _turns(record),
                "run_dir": str(d), "record": record["id"], "results": run,
                "evaluation_record": record})
            where = record["id"] if record["id"] == RESULTS_FILE else f"{EVALS_DIR}/{record['id']}"
            found.shown.append((str(d), where, f"{method_label(method)}, {label}, "
                                f"test set {record.get('eval_seed')} x {record['episodes']}"))
    return found


def summary_rows(entries: list[dict]) -> list[dict]:
    """Group ``entries`` (:func:`load_runs`) into rows of the table; returns one dict per row
    with its grouping keys, the seeds and their success rates, mean, std, the Wilson interval
    over all its episodes, the paper's number, first failures, turns and its ``entries``."""
    groups: dict[tuple, list[dict]] = defaultdict(list)
    for e in entries:
        key = (e["task"], e["method"], e["network"], e["head"], e["budget"], e["overrides"],
               e["made_with"], e["evaluation"],
               e["eval_seed"] if e["eval_seed"] is not None else -1, e["episodes"])
        groups[key].append(e)
    rows = []
    for key, members in sorted(groups.items(), key=lambda kv: tuple(map(str, kv[0]))):
        task, method, network, head, budget, other, made, evaluation, eval_seed, episodes = key
        members.sort(key=lambda e: (e["seed"] is None, e["seed"]))
        rates = np.array([e["success_rate"] for e in members])
        successes = sum(e["successes"] for e in members)
        total = sum(e["episodes"] for e in members)
        frames = [e["frames"] for e in members]
        stages = members[0]["stages"]  # task.stages is an override, so one value per group
        # (the paper's number beside a clean measurement only: not a smoke test, not perturbed)
        clean = evaluation == "-" and method != "oracle" and budget != "smoke"
        failures = None
        if all(e["first_failures"] is not None for e in members):
            failures = {}
            for e in members:
                for kind, per_stage in e["first_failures"].items():
                    into = failures.setdefault(kind, {})
                    for j, n in per_stage.items():
                        into[j] = into.get(j, 0) + n
        turns = None
        if all(e["turns"] is not None for e in members):
            turns = {k: [sum(e["turns"][k][i] for e in members) for i in (0, 1)]
                     for k in members[0]["turns"]}
        rows.append({
            "task": task, "method": method_label(method), "network": network, "head": head,
            "budget": budget,
            "overrides": other, "made_with": made, "evaluation": evaluation,
            "test_set": f"{eval_seed if eval_seed != -1 else '?'} x {episodes}",
            "seeds": [e["seed"] for e in members], "rates": rates.tolist(),
            "mean": float(rates.mean()), "std": float(rates.std()),
            "wilson_95": wilson_interval(successes, total), "episodes": total,
            "mean_frames": float(np.mean(frames)) if all(f is not None for f in frames) else None,
            "paper": paper_success(method, task, stages) if clean else None,
            "successes": successes, "first_failures": failures, "turns": turns,
            "entries": members})
    return rows


def stats_cells(row: dict) -> list[str]:
    """A row's statistics as table cells: seeds, success per seed, mean, std, 95% CI."""
    low, high = row["wilson_95"]
    return [", ".join(map(str, row["seeds"])), ", ".join(f"{x:.2f}" for x in row["rates"]),
            f"{row['mean']:.2f}", f"{row['std']:.2f}", f"[{low:.2f}, {high:.2f}]"]


def fraction(value: float | None) -> str:
    """A success rate as a table cell (``-`` for none)."""
    return "-" if value is None else f"{value:.2f}"


def overrides_cell(row: dict) -> str:
    """A row's overrides as a table cell, with the settings its runs were made with that the
    present defaults give differently."""
    return " ".join(row["overrides"].split() + made_with_note(row)) or "-"


def markdown(rows: list[dict]) -> str:
    """The summary table of ``rows`` (:func:`summary_rows`) as markdown."""
    lines = ["| task | method | network | head | budget | overrides | evaluation | test set | "
             "seeds | success per seed | mean | std | 95% CI (all episodes) | frames | paper |",
             "|---|---|---|---|---|---|---|---|---|---|---:|---:|---|---:|---:|"]
    for r in rows:
        frames = "-" if r["mean_frames"] is None else f"{r['mean_frames']:.0f}"
        lines.append(f"| {r['task']} | {r['method']} | {r['network']} | {r['head']} | "
                     f"{r['budget']} | {overrides_cell(r)} | {r['evaluation']} | "
                     f"{r['test_set']} | {' | '.join(stats_cells(r))} | {frames} | "
                     f"{fraction(r['paper'])} |")
    return "\n".join(lines)


def attribution_markdown(rows: list[dict]) -> str:
    """Per row of the summary: the episodes each kind of first failure ended, per stage
    (srlab/evaluation/attribution.py), over all the row's seeds."""
    head = " | ".join(k.replace("_", " ") for k in FAILURE_KINDS)
    lines = [f"| task | method | head | overrides | evaluation | test set | episodes | successes | "
             f"{head} |", "|---|---|---|---|---|---|---:|---:|" + "---:|" * len(FAILURE_KINDS)]
    for r in rows:
        if r["first_failures"] is None:
            continue
        cells = []
        for kind in FAILURE_KINDS:
            per_stage = r["first_failures"].get(kind, {})
            total = sum(per_stage.values())
            detail = ", ".join(f"s{j} {n}" for j, n in sorted(per_stage.items()))
            cells.append(f"{total} ({detail})" if total else "0")
        lines.append(f"| {r['task']} | {r['method']} | {r['head']} | {overrides_cell(r)} | "
                     f"{r['evaluation']} | {r['test_set']} | {r['episodes']} | {r['successes']} | "
                     f"{' | '.join(cells)} |")
    return "\n".join(lines) if len(lines) > 2 else ""


def turns_markdown(rows: list[dict]) -> str:
    """Per row: successes of episodes by the largest yaw a stage had to turn through where its
    reach began (from the true poses; the collector's far starts turn by up to half of
    ``collector.yaw_range_deg`` either way)."""
    bins = [label for label, _, _ in TURN_BINS]
    lines = ["| task | method | overrides | evaluation | test set | "
             + " | ".join(f"turn {b} deg" for b in bins) + " |",
             "|---|---|---|---|---|" + "---:|" * len(bins)]
    for r in rows:
        if r["turns"] is None:
            continue
        cells = [f"{r['turns'][b][0]}/{r['turns'][b][1]}" for b in bins]
        lines.append(f"| {r['task']} | {r['method']} | {overrides_cell(r)} | "
                     f"{r['evaluation']} | {r['test_set']} | {' | '.join(cells)} |")
    return "\n".join(lines) if len(lines) > 2 else ""


def notes(found: Collection) -> str:
    """Which record every number comes from, and what was left out."""
    lines = ["Evaluations shown:"] + [f"- {d}: {rec} ({why})" for d, rec, why in found.shown]
    if found.hidden:
        lines += ["Superseded by a later evaluation with the same settings (not shown):"]
        lines += [f"- {d}: {EVALS_DIR}/{rec}" for d, rec in found.hidden]
    if found.failed:
        lines += ["Failed jobs:"] + [f"- {d}: {err}" for d, err in found.failed]
    if found.skipped:
        lines += ["Skipped:"] + [f"- {d}: {why}" for d, why in found.skipped]
    return "\n".join(lines)


def write_csv(rows: list[dict], path: Path) -> None:
    fields = ["task", "method", "network", "head", "budget", "overrides", "made_with", "evaluation",
              "test_set", "seeds", "rates", "mean", "std", "ci_low", "ci_high", "episodes",
              "mean_frames", "paper"]
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        for r in rows:
            writer.writerow({**{k: r[k] for k in fields if k in r},
                             "seeds": " ".join(map(str, r["seeds"])),
                             "rates": " ".join(f"{x:.4f}" for x in r["rates"]),
                             "ci_low": r["wilson_95"][0], "ci_high": r["wilson_95"][1]})


def render(found: Collection) -> str:
    rows = summary_rows(found.entries)
    table = markdown(rows) if rows else "(no evaluated runs)"
    failures = attribution_markdown(rows)
    if failures:
        table += f"\n\nFirst failures (episodes; per stage s<j>):\n\n{failures}"
    turns = turns_markdown(rows)
    if turns:
        table += ("\n\nSuccesses by the largest yaw a stage began turned from its bottleneck "
                  f"(successes/episodes):\n\n{turns}")
    return f"{table}\n\n{notes(found)}"


def write_summary(run_dirs: list[Path], out_dir: Path) -> tuple[str, Collection]:
    """Write ``summary.md`` and ``summary.csv`` for ``run_dirs`` into ``out_dir``; returns the
    markdown (table and notes) and what was found."""
    found = load_runs(run_dirs)
    text = render(found)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "summary.md").write_text(text + "\n")
    write_csv(summary_rows(found.entries), out_dir / "summary.csv")
    return text, found


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dirs", nargs="+", type=Path)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.out is not None:
        text, found = write_summary(args.run_dirs, args.out)
    else:
        found = load_runs(args.run_dirs)
        text = render(found)
    if not found.entries and not found.failed:
        print(f"srlab: error: no evaluated run among the {len(args.run_dirs)} directories "
              f"given\n{notes(found)}", file=sys.stderr)
        raise SystemExit(2)
    print(text)


if __name__ == "__main__":
    main()
