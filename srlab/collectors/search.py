"""Where the active collector looks: a cross-entropy search over start-pose offsets, asked
and told one population at a time so that it can pause (and be saved) between visits, and the
order in which candidates are toured."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np


@dataclass
class CrossEntropySearch:
    """Cross-entropy maximisation over a box, as ask/tell so the search can pause between
    evaluations. The first population is uniform over the box; later ones are Gaussian around
    the elites of the last (clipped to the box), with std at least ``min_std`` of the box."""

    low: np.ndarray
    high: np.ndarray
    population: int
    elites: int
    min_std: float = 0.05
    mean: np.ndarray | None = None
    std: np.ndarray | None = None
    initial: Callable[[np.random.Generator, int], np.ndarray] | None = None

    def ask(self, rng: np.random.Generator) -> np.ndarray:
        """The next population (population, dim); the first from ``initial`` if given."""
        if self.mean is None:
            if self.initial is not None:
                return np.clip(self.initial(rng, self.population), self.low, self.high)
            return rng.uniform(self.low, self.high, size=(self.population, len(self.low)))
        points = rng.normal(self.mean, self.std, size=(self.population, len(self.low)))
        return np.clip(points, self.low, self.high)

    def tell(self, points: np.ndarray, values: np.ndarray) -> None:
        best = points[np.argsort(values)[::-1][: self.elites]]
        floor = self.min_std * (self.high - self.low)
        self.mean, self.std = best.mean(axis=0), np.maximum(best.std(axis=0), floor)

    def state(self) -> dict:
        return {"mean": None if self.mean is None else self.mean.tolist(),
                "std": None if self.std is None else self.std.tolist()}

    def restore(self, state: dict) -> None:
        self.mean = None if state["mean"] is None else np.asarray(state["mean"], float)
        self.std = None if state["std"] is None else np.asarray(state["std"], float)


def maximise(objective, search: CrossEntropySearch, iterations: int,
             rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Run ``iterations`` rounds of ``search`` on ``objective(points) -> values``; returns every
    point evaluated and its value."""
    points, values = [], []
    for _ in range(iterations):
        batch = search.ask(rng)
        scores = np.asarray(objective(batch), float)
        search.tell(batch, scores)
        points.append(batch)
        values.append(scores)
    return np.concatenate(points), np.concatenate(values)


def nearest_first(start: np.ndarray, poses: list[np.ndarray]) -> list[int]:
    """Indices of ``poses`` in greedy nearest-neighbour order from ``start`` (shorter visits)."""
    left, order, here = list(range(len(poses))), [], start[:3]
    while left:
        k = min(left, key=lambda i: np.linalg.norm(poses[i][:3] - here))
        left.remove(k)
        order.append(k)
        here = poses[k][:3]
    return order
