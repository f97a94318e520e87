"""What every schema shares: the repository's folders, names of phases and parts, and the
one-line error that names a bad key."""

from __future__ import annotations

from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
CONF_DIR = REPO_ROOT / "conf"
TASKS_DIR = REPO_ROOT / "tasks"

# Half extents (m) of the table top in tasks/common/world.xml, centred on the origin.
TABLE_HALF_EXTENTS = (0.70, 0.60)
PHASES = ("all", "demo", "collect", "train", "eval", "oracle")
# The learned parts of the test-time controller that eval.oracle can replace by ground truth.
ORACLE_PARTS = ("stage", "reach", "reached")
# Where the test-time controller takes a bottleneck's height from (network.height).
HEIGHT_SOURCES = ("learned", "demo")
# What every Self-Replay net's input may be normalised by (network.input_norm).
INPUT_NORMS = ("none", "channel_mean", "chroma", "chroma_luma")
# What the test-time controller does when r_j fires on a stage only its memory holds
# (network.replay_agree; srlab.methods.controller.SelfReplayController).
REPLAY_AGREE = ("none", "hold", "back", "held")


class ConfigError(ValueError):
    """A config value is out of range; the message starts with the full key."""


def require(ok: bool, key: str, message: str) -> None:
    if not ok:
        raise ConfigError(f"{key}: {message}")
