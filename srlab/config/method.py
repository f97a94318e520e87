"""The ``method`` group: what a run collects, trains and evaluates (``srlab.methods``)."""

from __future__ import annotations

from dataclasses import dataclass

from omegaconf import MISSING


@dataclass
class MethodConfig:
    """A method: its class (a :class:`srlab.methods.method.Method`) and its name in results."""

    _target_: str = MISSING
    name: str = MISSING
