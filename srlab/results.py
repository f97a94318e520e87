"""Success statistics and the run's ``results.json``."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np


def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """95% Wilson score interval of a success rate."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def summarize(episodes: list[dict]) -> dict[str, Any]:
    successes = sum(bool(e["success"]) for e in episodes)
    n = len(episodes)
    low, high = wilson_interval(successes, n)
    return {"episodes": n, "successes": successes,
            "success_rate": successes / n if n else 0.0, "wilson_95": [low, high]}


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_results(run_dir: Path, results: dict[str, Any]) -> Path:
    """Merge ``results`` into ``run_dir/results.json`` (phases add their parts) atomically."""
    path = Path(run_dir) / "results.json"
    merged = json.loads(path.read_text()) if path.is_file() else {}
    merged.update(_jsonable(results))
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(merged, indent=2, sort_keys=True) + "\n")
    tmp.replace(path)
    return path
