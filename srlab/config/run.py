"""The run as a whole: labels, budget, logger, evaluation and the top-level keys."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional

from omegaconf import MISSING

from srlab.config.base import ORACLE_PARTS, PHASES, require

INTERACTIONS = ("replay", "learned")
ACCELERATORS = ("auto", "cpu", "gpu", "cuda", "mps")
# Lightning's strategies srlab's fit can run under: one device, or one process per device
# started by spawning (the fit alone). Lightning's ``ddp`` starts each further device by running
# the command line again, here the whole run, demo and collection included, so it is refused.
STRATEGIES = ("auto", "ddp_spawn")
FRAME_SOURCES = ("auto", "memory", "mapped")
# Lightning's precisions srlab's fits take: full float32 (the default, and what every result
# here was measured with), or mixed precision on an accelerator that has it.
PRECISIONS = ("32-true", "16-mixed", "bf16-mixed")


@dataclass
class LabelConfig:
    """How poses become training labels, and the collector's approach controller.

    The reaching label is a proportional controller toward the bottleneck in the gripper
    frame, clipped to the backend's limits; the collector executes exactly that controller,
    so its trajectories are what the learned policy should do.
    """

    # High enough that the label stays large near the bottleneck (at 1 cm, half the speed
    # limit), where a regression error would otherwise stall the gripper; below 1 / control dt
    # so the controller never overshoots.
    gain_linear: float = 5.0  # 1/s
    gain_yaw: float = 4.0  # 1/s

    def __post_init__(self) -> None:
        require(self.gain_linear > 0, "labels.gain_linear", "must be > 0")
        require(self.gain_yaw > 0, "labels.gain_yaw", "must be > 0")


@dataclass
class BudgetConfig:
    """How much robot time and compute a run may spend."""

    name: str = MISSING
    trajectories_per_stage: int = 60
    epochs: int = 20
    batch_size: int = 64
    eval_episodes: int = 20
    # Caps every test episode's control steps below the task's own limit (null: no cap).
    max_episode_steps: Optional[int] = None
    # Self-Replay's fit ends before budget.epochs once, on stop_patience validation epochs
    # running, the reaching error near a bottleneck is at most this share of the task's
    # tolerance in mm (val/near_error_mm) and in degrees (val/near_yaw_error_deg) and every
    # stage is named right (callbacks/tolerance_stop.py). 0: every epoch (the paper).
    stop_within_tolerance: float = 0.0
    stop_patience: int = 3
    # Caps an RL method's robot seconds of exploration (method.exploration_s; null: no cap).
    exploration_s: Optional[float] = None

    def __post_init__(self) -> None:
        require(self.trajectories_per_stage > 0, "budget.trajectories_per_stage", "must be > 0")
        require(self.epochs > 0, "budget.epochs", "must be > 0")
        require(self.batch_size > 0, "budget.batch_size", "must be > 0")
        require(self.eval_episodes > 0, "budget.eval_episodes", "must be > 0")
        require(self.max_episode_steps is None or self.max_episode_steps > 0,
                 "budget.max_episode_steps", "must be > 0 or null")
        require(0 <= self.stop_within_tolerance <= 1, "budget.stop_within_tolerance",
                "must be in [0, 1]")
        require(self.stop_patience >= 1, "budget.stop_patience", "must be >= 1")
        require(self.exploration_s is None or self.exploration_s > 0, "budget.exploration_s",
                "must be > 0 or null")


@dataclass
class LoggerConfig:
    """Where metrics go: a Lightning logger class and its arguments (``_target_: null``: none).

    The run directory is passed as ``save_dir``; nothing is ever sent over the network.
    """

    _target_: Optional[str] = None
    name: str = MISSING
    kwargs: Dict[str, Any] = field(default_factory=dict)


@dataclass
class TrainerConfig:
    """Where the networks train: the Lightning Trainer's arguments of the same names, for every
    method trained through Lightning (srlab/learning/train.py: resumable_fit).

    ``devices`` > 1 runs the fit in one process per device (``strategy: ddp_spawn``; on CPUs
    with the gloo backend). ``budget.batch_size`` stays the batch of one optimiser step: each
    device takes ``budget.batch_size / devices`` of it, and the gradients are averaged.
    """

    accelerator: str = "auto"
    devices: int = 1
    strategy: str = "auto"
    # Where training reads the frames from: memory (all read in at the start) | mapped (memory-
    # mapped from an uncompressed copy in the dataset folder, so memory stays flat in the
    # dataset's size; srlab/data/dataset.py) | auto: mapped where the frames would take more
    # than a quarter of the memory available. The same batches either way.
    frames: str = "auto"
    # Arithmetic of the fit: 32-true | 16-mixed (CUDA) | bf16-mixed (CUDA with bf16, or CPU).
    precision: str = "32-true"

    def __post_init__(self) -> None:
        require(self.accelerator in ACCELERATORS, "trainer.accelerator",
                f"one of {', '.join(ACCELERATORS)}, got {self.accelerator!r}")
        require(self.devices >= 1, "trainer.devices", f"must be >= 1, got {self.devices}")
        require(self.strategy in STRATEGIES, "trainer.strategy",
                f"one of {', '.join(STRATEGIES)}, got {self.strategy!r} (ddp would run the whole "
                "command again per device)")
        require(self.frames in FRAME_SOURCES, "trainer.frames",
                f"one of {', '.join(FRAME_SOURCES)}, got {self.frames!r}")
        require(self.precision in PRECISIONS, "trainer.precision",
                f"one of {', '.join(PRECISIONS)}, got {self.precision!r}")
        require(self.devices == 1 or self.strategy == "ddp_spawn", "trainer.strategy",
                f"trainer.devices={self.devices} needs trainer.strategy=ddp_spawn")


@dataclass
class LightingConfig:
    """Test-time lighting. ``moved``: the key light comes from ``azimuth_deg`` (about z, from
    +x) at ``elevation_deg`` above the table, its diffuse scaled by ``brightness``, the
    headlight by ``headlight``. Training always uses the scene's own lighting."""

    moved: bool = False
    azimuth_deg: float = 200.0
    elevation_deg: float = 35.0
    brightness: float = 1.6
    headlight: float = 0.6

    def __post_init__(self) -> None:
        require(0 < self.elevation_deg <= 90, "eval.lighting.elevation_deg", "must be in (0, 90]")
        require(self.brightness >= 0, "eval.lighting.brightness", "must be >= 0")
        require(self.headlight >= 0, "eval.lighting.headlight", "must be >= 0")


@dataclass
class EvalConfig:
    """Test-time settings: how many configurations, drawn from which seed, and perturbations
    that training never sees (srlab/sim/perturb.py): distractor objects, moved lighting, and a
    disturbance that undoes one completed stage per episode."""

    episodes: int = 20
    seed: int = 1000
    videos: int = 2
    distractors: int = 0
    lighting: LightingConfig = field(default_factory=LightingConfig)
    disturbance: bool = False
    # Diagnosis only: learned parts of the test-time controller replaced by the simulator's
    # truth, any of stage, reach, reached (srlab/evaluation/attribution.py).
    oracle: List[str] = field(default_factory=list)
    # Each stage's interaction: replay (the paper's method: the demo's actions, open-loop) |
    # learned (the paper's appendix: a BC policy per stage from operator demos that start near
    # the bottleneck; srlab/methods/learned_interaction.py). Self-Replay only.
    interaction: str = "replay"
    # learned: operator demos per stage, starting up to (m across, m up, deg of yaw) off the
    # true bottleneck.
    interaction_demos: int = 10
    interaction_start: List[float] = field(default_factory=lambda: [0.01, 0.005, 5.0])

    def __post_init__(self) -> None:
        bad = [p for p in self.oracle if p not in ORACLE_PARTS]
        require(not bad and len(set(self.oracle)) == len(self.oracle), "eval.oracle",
                 f"a list of distinct parts among {', '.join(ORACLE_PARTS)}, got {list(self.oracle)}")
        require(self.episodes > 0, "eval.episodes", f"must be > 0, got {self.episodes}")
        require(self.seed >= 0, "eval.seed", "must be >= 0")
        require(self.videos >= 0, "eval.videos", "must be >= 0")
        require(self.interaction in INTERACTIONS, "eval.interaction",
                f"one of {', '.join(INTERACTIONS)}, got {self.interaction!r}")
        require(self.interaction_demos >= 1, "eval.interaction_demos",
                f"must be >= 1, got {self.interaction_demos}")
        require(len(self.interaction_start) == 3 and min(self.interaction_start) >= 0,
                "eval.interaction_start", "three non-negative numbers (m across, m up, deg), "
                f"got {list(self.interaction_start)}")
        require(0 <= self.distractors <= 12, "eval.distractors",
                 f"must be in [0, 12], got {self.distractors}")


@dataclass
class Config:
    """The whole run. ``seed`` derives every random draw except the test set (``eval.seed``)."""

    seed: int = 0
    phase: str = "all"
    # A finished run directory whose demo and collected data this run trains on instead of
    # collecting its own (its task, robot, collector, labels, seed and trajectory budget must
    # be this run's): network and head ablations without repeating the collection.
    data_from: Optional[str] = None
    task: Any = MISSING
    robot: Any = MISSING
    method: Any = MISSING
    budget: Any = MISSING
    collector: Any = MISSING
    network: Any = MISSING
    head: Any = MISSING
    logger: Any = MISSING
    labels: LabelConfig = field(default_factory=LabelConfig)
    trainer: TrainerConfig = field(default_factory=TrainerConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)

    def __post_init__(self) -> None:
        require(self.phase in PHASES, "phase", f"unknown phase '{self.phase}'; one of {', '.join(PHASES)}")
        require(self.seed >= 0, "seed", "must be >= 0")
        if hasattr(self.network, "yaw_prior") and hasattr(self.head, "name"):
            require("half_turn" not in self.network.yaw_prior or self.head.name != "velocity",
                    "network.yaw_prior", "half_turn needs a pose head (head=pose_log or pose)")
        if getattr(self.network, "warm_start", False):
            require(getattr(self.collector, "name", "active") == "active", "network.warm_start",
                    "starts from the active collector's networks: collector=active only")
        if self.trainer.devices > 1:
            method = getattr(self.method, "name", "self_replay")
            require(method == "self_replay", "trainer.devices",
                    f"method={method} trains on one device; several are for method=self_replay")
            batch = getattr(self.budget, "batch_size", self.trainer.devices)
            require(batch % self.trainer.devices == 0, "trainer.devices",
                    f"must divide budget.batch_size ({batch}): each device takes an equal share")
        if self.data_from is not None:
            # (absolute, so that the run's record names it the same from any directory)
            self.data_from = str(Path(self.data_from).expanduser().resolve())
