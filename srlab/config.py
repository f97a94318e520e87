"""Structured schemas of every config group, and the checks that run at compose time.

Each group's YAML files start from a ``base_*`` node stored here, so OmegaConf rejects unknown
keys and wrong types while composing; :func:`validate` then builds the dataclasses, whose
``__post_init__`` checks ranges and names the offending key.
"""

from __future__ import annotations

import dataclasses
import difflib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, OmegaConf

REPO_ROOT = Path(__file__).resolve().parent.parent
CONF_DIR = REPO_ROOT / "conf"
TASKS_DIR = REPO_ROOT / "tasks"

# Half extents (m) of the table top in tasks/common/world.xml, centred on the origin.
TABLE_HALF_EXTENTS = (0.70, 0.60)
PHASES = ("all", "demo", "collect", "train", "eval", "oracle")
# The learned parts of the test-time controller that eval.oracle can replace by ground truth.
ORACLE_PARTS = ("stage", "reach", "reached")
# Where the test-time controller takes a bottleneck's height from (network.height).
HEIGHT_SOURCES = ("learned", "demo")


class ConfigError(ValueError):
    """A config value is out of range; the message starts with the full key."""


def _require(ok: bool, key: str, message: str) -> None:
    if not ok:
        raise ConfigError(f"{key}: {message}")


@dataclass
class PlacementConfig:
    """Where a task's objects are placed: uniformly in a rectangle, yaw in a range, no overlaps."""

    center: List[float] = field(default_factory=lambda: [0.0, 0.0])
    size: List[float] = field(default_factory=lambda: [0.30, 0.20])
    yaw_range_deg: float = 120.0
    min_gap: float = 0.01
    max_tries: int = 1000

    def __post_init__(self) -> None:
        key = "task.placement"
        _require(len(self.center) == 2, f"{key}.center", "needs two values (x, y)")
        _require(len(self.size) == 2, f"{key}.size", "needs two values (x, y)")
        _require(all(s > 0 for s in self.size), f"{key}.size", f"must be positive, got {self.size}")
        for axis in range(2):
            reach = abs(self.center[axis]) + self.size[axis] / 2
            _require(
                reach <= TABLE_HALF_EXTENTS[axis],
                f"{key}.size",
                f"area {self.size} at {self.center} reaches {reach:.3f} m from the table centre "
                f"along {'xy'[axis]}, beyond the table's half extent {TABLE_HALF_EXTENTS[axis]} m",
            )
        _require(0 <= self.yaw_range_deg <= 360, f"{key}.yaw_range_deg", "must be in [0, 360]")
        _require(self.min_gap >= 0, f"{key}.min_gap", "must be >= 0")
        _require(self.max_tries > 0, f"{key}.max_tries", "must be > 0")


@dataclass
class TaskConfig:
    """A task: its class, its scene folder under ``tasks/``, placement and episode length."""

    _target_: str = MISSING
    name: str = MISSING
    placement: PlacementConfig = field(default_factory=PlacementConfig)
    keypoints: int = 16
    max_episode_steps: int = 600
    # "Bottleneck reached" (the label of r_j): within this distance and yaw of the bottleneck.
    # Set per task inside what its interaction tolerates (python -m srlab.tools.tolerance).
    reached_position: float = 0.005  # m
    reached_yaw_deg: float = 10.0
    # Full range of yaw offsets (deg) of the collector's near starts (collector.near_yaw_deg,
    # unless that is set). Test placements turn the objects, so the gripper can arrive close to
    # the bottleneck still turned by tens of degrees; the returns must show it there. Keep it
    # inside the reference objects' symmetry (stack's cubes look the same every 90 degrees)
    # and where the yaw can be seen at all (cup's round body).
    near_yaw_deg: float = 40.0

    def __post_init__(self) -> None:
        _require((TASKS_DIR / self.name / "scene.xml").is_file(), "task.name",
                 f"no scene at tasks/{self.name}/scene.xml")
        _require(0 <= self.near_yaw_deg <= 360, "task.near_yaw_deg", "must be in [0, 360]")
        _require(self.reached_position > 0, "task.reached_position", "must be > 0")
        _require(self.reached_yaw_deg > 0, "task.reached_yaw_deg", "must be > 0")
        _require(4 <= self.keypoints <= 64, "task.keypoints", "must be in [4, 64]")
        _require(self.max_episode_steps > 0, "task.max_episode_steps", "must be > 0")


@dataclass
class StackTaskConfig(TaskConfig):
    """Stacking: 1 stage grasps cube A, 2 also place it on the pad, 4 also stack B on A."""

    stages: int = 4

    def __post_init__(self) -> None:
        super().__post_init__()
        _require(self.stages in (1, 2, 4), "task.stages", f"must be 1, 2 or 4, got {self.stages}")


@dataclass
class RobotConfig:
    """The robot backend: control rate, limits, workspace, camera."""

    _target_: str = MISSING
    control_hz: float = 20.0
    physics_timestep: float = 0.002
    max_linear_speed: float = 0.10  # m/s, norm of (v_x, v_y, v_z)
    max_yaw_rate: float = 0.8  # rad/s
    # Box the tool centre point may occupy (m). z_min keeps the fingertips 2 mm off the table.
    workspace_low: List[float] = field(default_factory=lambda: [-0.35, -0.27, 0.012])
    workspace_high: List[float] = field(default_factory=lambda: [0.35, 0.27, 0.35])
    start_pose: List[float] = field(default_factory=lambda: [0.0, 0.0, 0.15, 0.0])
    image_size: int = 64
    # Wrist images rendered at this many times image_size and area-averaged down to it:
    # anti-aliased, so an edge a fraction of a pixel away changes its pixel by that fraction
    # (cut's pi_1 estimated its bottleneck 2.2 mm off with 1, 0.4 to 0.8 mm with 2:
    # docs/results/2026-12-16_anti-aliasing-and-stages.md). 1: one sample per pixel, the
    # worlds before 2026-12-16.
    supersample: int = 2
    finger_friction: float = 1.0
    finger_open: float = 0.04  # m per finger; the closed target is 0
    settle_tolerance: float = 0.0005  # m, for move_to
    max_settle_steps: int = 20

    def __post_init__(self) -> None:
        _require(self.control_hz > 0, "robot.control_hz", "must be > 0")
        _require(self.physics_timestep > 0, "robot.physics_timestep", "must be > 0")
        substeps = 1.0 / (self.control_hz * self.physics_timestep)
        _require(abs(substeps - round(substeps)) < 1e-6 and round(substeps) >= 1,
                 "robot.control_hz", f"1 / (control_hz * physics_timestep) = {substeps:.3f} "
                 "must be a whole number of physics substeps")
        _require(self.max_linear_speed > 0, "robot.max_linear_speed", "must be > 0")
        _require(self.max_yaw_rate > 0, "robot.max_yaw_rate", "must be > 0")
        _require(len(self.workspace_low) == 3 and len(self.workspace_high) == 3,
                 "robot.workspace_low", "workspace bounds need three values (x, y, z)")
        for axis in range(3):
            _require(self.workspace_low[axis] < self.workspace_high[axis], "robot.workspace_low",
                     f"must be below robot.workspace_high along {'xyz'[axis]}")
        for axis in range(2):
            _require(max(abs(self.workspace_low[axis]), abs(self.workspace_high[axis]))
                     <= TABLE_HALF_EXTENTS[axis], "robot.workspace_high",
                     f"workspace leaves the table along {'xy'[axis]}")
        _require(self.workspace_low[2] > 0, "robot.workspace_low", "z must be above the table (> 0)")
        _require(len(self.start_pose) == 4, "robot.start_pose", "needs (x, y, z, yaw)")
        _require(all(self.workspace_low[a] <= self.start_pose[a] <= self.workspace_high[a]
                     for a in range(3)), "robot.start_pose", "must lie inside the workspace")
        _require(16 <= self.image_size <= 512, "robot.image_size", "must be in [16, 512]")
        _require(1 <= self.supersample <= 4, "robot.supersample", "must be in [1, 4]")
        _require(self.supersample == 1 or self.image_size * self.supersample <= 512,
                 "robot.supersample", "image_size * supersample must be <= 512")
        _require(self.finger_friction >= 0, "robot.finger_friction", "must be >= 0")
        _require(0 < self.finger_open <= 0.04, "robot.finger_open", "must be in (0, 0.04]")

    @property
    def substeps(self) -> int:
        return int(round(1.0 / (self.control_hz * self.physics_timestep)))

    @property
    def control_dt(self) -> float:
        return 1.0 / self.control_hz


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
        _require(self.gain_linear > 0, "labels.gain_linear", "must be > 0")
        _require(self.gain_yaw > 0, "labels.gain_yaw", "must be > 0")


@dataclass
class CollectorConfig:
    """Self-Replay collection: where trajectories start, how they return to the bottleneck.

    Start poses are drawn around each stage's bottleneck: horizontal offsets uniform in
    +-``xy_range`` (world frame; the default covers the offsets between two objects placed in
    the 30 x 20 cm area), height uniform from the bottleneck's up to ``z_max``, yaw offset
    uniform in +-``yaw_range_deg`` / 2; or, for a ``near_fraction`` of them, in the small
    ``near_*`` box above the bottleneck.
    """

    _target_: str = MISSING
    name: str = MISSING
    xy_range: List[float] = field(default_factory=lambda: [0.25, 0.18])
    z_max: float = 0.20
    yaw_range_deg: float = 150.0
    # How far starts' yaw offsets spread over +-yaw_range_deg / 2. uniform: evenly.
    # triangular: as the yaw between two objects that are each turned evenly by up to a
    # quarter of the range (the sum of two such draws): most starts turned little, some as far
    # as the test placements can turn one object from another.
    yaw_distribution: str = "uniform"
    # A share of the returns starts close to the bottleneck, where precision is decided: the
    # far returns alone all reach it along a few converging lines.
    near_fraction: float = 0.4
    near_xy: float = 0.04  # m, half extent
    near_z: float = 0.04  # m above the bottleneck
    # m below the bottleneck that near starts may also reach (0: never below it, as in the
    # paper, which keeps the robot above the objects): returns from below teach the reaching
    # nets to climb back after an overshoot.
    near_z_below: float = 0.0
    near_yaw_deg: Optional[float] = None  # full range; null: the task's task.near_yaw_deg
    # The first this many returns of every stage after the first start where the previous
    # stage's replayed interaction left the gripper (the first exactly there, the others
    # within half the near box): the state a test episode begins the stage in.
    interaction_end_starts: int = 0
    # Stages entered holding an object: besides the demo's grasp, this many more, each taken
    # again after putting the object back (the grasp replayed backwards), from the grasp's
    # bottleneck moved by up to +-regrasp_xy (m) and +-regrasp_yaw_deg / 2; the returns are
    # split evenly among the grasps. Their labels are where the gripper must be to hold the
    # object where the demo had it, from the simulator's true poses (a privileged label;
    # 0 turns it off and every label is the demo's bottleneck, as in the paper).
    # The returns' commands disturbed by this fraction of their size (DART; labels stay
    # exact): the bottleneck reached from every side, not along straight lines only.
    return_noise: float = 0.0
    regrasps: int = 0
    regrasp_xy: float = 0.008
    regrasp_yaw_deg: float = 8.0
    max_steps_per_trajectory: int = 200
    stop_position: float = 0.001  # m: a return ends this close to the bottleneck
    stop_yaw_deg: float = 0.3
    # Recorded frames per stage; null: the random collector makes budget.trajectories_per_stage
    # returns, the active one collects as many frames as those would hold. Set it to give both
    # collectors exactly the same data budget.
    frames_per_stage: Optional[int] = None

    def __post_init__(self) -> None:
        _require(len(self.xy_range) == 2 and all(r >= 0 for r in self.xy_range),
                 "collector.xy_range", "needs two non-negative half extents (m)")
        _require(0 < self.z_max <= 0.35, "collector.z_max", "must be in (0, 0.35] m")
        _require(0 <= self.yaw_range_deg <= 360, "collector.yaw_range_deg", "must be in [0, 360]")
        _require(self.yaw_distribution in ("uniform", "triangular"), "collector.yaw_distribution",
                 f"must be uniform or triangular, not {self.yaw_distribution!r}")
        _require(self.max_steps_per_trajectory > 0, "collector.max_steps_per_trajectory",
                 "must be > 0")
        _require(self.stop_position > 0, "collector.stop_position", "must be > 0")
        _require(0 <= self.near_fraction <= 1, "collector.near_fraction", "must be in [0, 1]")
        _require(self.near_xy >= 0 and self.near_z >= 0, "collector.near_xy",
                 "near-start ranges must be >= 0")
        _require(self.near_yaw_deg is None or 0 <= self.near_yaw_deg <= 360,
                 "collector.near_yaw_deg", "must be in [0, 360] or null")
        _require(0 <= self.near_z_below <= 0.03, "collector.near_z_below", "must be in [0, 0.03] m")
        _require(self.interaction_end_starts >= 0, "collector.interaction_end_starts",
                 "must be >= 0")
        _require(self.regrasps >= 0, "collector.regrasps", "must be >= 0")
        _require(0 <= self.return_noise <= 2, "collector.return_noise", "must be in [0, 2]")
        _require(0 <= self.regrasp_xy <= 0.02, "collector.regrasp_xy", "must be in [0, 0.02] m")
        _require(0 <= self.regrasp_yaw_deg <= 45, "collector.regrasp_yaw_deg",
                 "must be in [0, 45]")
        _require(self.frames_per_stage is None or self.frames_per_stage > 0,
                 "collector.frames_per_stage", "must be > 0 or null")


@dataclass
class ActiveCollectorConfig(CollectorConfig):
    """Active Self-Replay (srlab/collectors/active.py): ``random_cycles`` random returns per stage, then
    rounds of (train ``epochs_per_round`` epochs, warm-started; a cross-entropy search of
    ``iterations`` x ``population`` physically visited start poses refitted to the
    ``elites`` worst, each candidate starting a recorded return, or with ``visits=tour``
    toured in one recorded drive and the ``returns_per_round`` worst returned from) until no
    candidate's error exceeds ``error_threshold`` (delta_err), the stage's frame budget is
    spent, or ``max_rounds`` rounds ran. The search box is the random collector's far range."""

    random_cycles: int = 75
    population: int = 8
    elites: int = 3
    iterations: int = 2
    returns_per_round: int = 8
    error_threshold: float = 0.01
    epochs_per_round: int = 2
    max_rounds: int = 30
    min_std: float = 0.05  # of the box, per dimension
    # What "the networks' error" at a pose is (ActiveCollector.errors): relative | absolute.
    error_metric: str = "relative"
    # Copies of each candidate's image with the other objects shuffled that its error is
    # averaged over (0: the image as seen in the demo scene only).
    shuffled_views: int = 2
    # How candidates are visited: return (each starts a recorded Self-Replay return, the
    # drive out unrecorded) | tour (one recorded drive through them all, then returns from
    # the returns_per_round worst).
    visits: str = "return"

    def __post_init__(self) -> None:
        super().__post_init__()
        _require(self.random_cycles >= 1, "collector.random_cycles", "must be >= 1")
        _require(self.population >= 2, "collector.population", "must be >= 2")
        _require(1 <= self.elites <= self.population, "collector.elites",
                 f"must be in [1, collector.population={self.population}]")
        _require(self.iterations >= 1, "collector.iterations", "must be >= 1")
        _require(self.returns_per_round >= 1, "collector.returns_per_round", "must be >= 1")
        _require(self.error_threshold >= 0, "collector.error_threshold", "must be >= 0")
        _require(self.epochs_per_round >= 1, "collector.epochs_per_round", "must be >= 1")
        _require(self.max_rounds >= 1, "collector.max_rounds", "must be >= 1")
        _require(0 < self.min_std <= 1, "collector.min_std", "must be in (0, 1]")
        _require(self.error_metric in ("relative", "absolute"), "collector.error_metric",
                 f"must be relative or absolute, not {self.error_metric!r}")
        _require(self.shuffled_views >= 0, "collector.shuffled_views", "must be >= 0")
        _require(self.visits in ("return", "tour"), "collector.visits",
                 f"must be return or tour, not {self.visits!r}")


@dataclass
class NetworkConfig:
    """The networks and their training: a DSAE per net (the paper) or one shared encoder."""

    _target_: str = MISSING
    name: str = MISSING
    shared_encoder: bool = False
    lr: float = 1e-3
    # constant (the paper's Adam) | cosine: decays to 1% of lr over the fit (srlab/learning/learner.py)
    lr_schedule: str = "constant"
    weight_decay: float = 0.0
    recon_weight: float = 1.0
    reached_pos_weight: float = 2.0
    hidden: List[int] = field(default_factory=lambda: [256, 256])
    val_fraction: float = 0.1
    # Test time: r_j(o) above this fires the replay; null: the head's reached_threshold.
    reached_threshold: Optional[float] = None
    # ...and only while pi_j's command says the bottleneck is within this many times the
    # task's reached_position (0: the classifier alone decides, as in the paper).
    reached_agreement: float = 2.0
    # ...and only once it said so on this many control steps running (1: at once, the paper).
    reached_frames: int = 3
    # Test time: where the bottleneck's height comes from. learned: the image (the paper);
    # demo: the demo's bottleneck height, every object standing on the table, against the
    # robot's own height (kinematics); pi_j and r_j then judge the horizontal offset and yaw.
    height: str = "demo"
    # Test time: the stage network's argmax runs only over stages up to the one after the last
    # replayed interaction (a stage is completed only by replaying it; going back stays free).
    stage_gate: bool = True
    # Test time: going back below the stage after the last replayed interaction needs the stage
    # network to name an earlier stage on this many control steps running (100: 5 s at 20 Hz;
    # 1: at once, the paper).
    stage_back_steps: int = 100
    # Share of training frames in which the objects a stage is not about are erased and
    # pasted elsewhere (srlab.learning.datamodule.shuffle_others; masks from the simulator's
    # segmentation). 0 trains on the frames exactly as the paper does.
    shuffle_others: float = 0.8
    # Every training frame's brightness, colour balance and a brightness ramp changed by up to
    # this fraction (srlab.learning.datamodule.jitter_colours): for a moved light. 0: off (the paper).
    colour_jitter: float = 0.0
    # Share of training frames given 1 to 4 flat shapes of any colour on the table (pixels
    # from the simulator's segmentation): for distractors. 0: off (the paper). 0.5 since
    # 2026-12-16: fork, hammer, cut and cup on eval.seed=2000 won 38 more of 80 episodes with
    # 4 distractors, 3 fewer clean.
    distractors: float = 0.5
    # Share of the stage net's training frames in which each group of objects that touch or
    # overlap is moved on its own (srlab.learning.datamodule.shuffle_groups): the one scene's
    # arrangement of the groups then tells no stage. 0: off (the paper).
    stage_shuffle: float = 0.0

    def __post_init__(self) -> None:
        _require(self.lr > 0, "network.lr", "must be > 0")
        _require(self.lr_schedule in ("constant", "cosine"), "network.lr_schedule",
                 f"must be constant or cosine, not {self.lr_schedule!r}")
        _require(self.weight_decay >= 0, "network.weight_decay", "must be >= 0")
        _require(self.recon_weight >= 0, "network.recon_weight", "must be >= 0")
        _require(self.reached_pos_weight > 0, "network.reached_pos_weight", "must be > 0")
        _require(len(self.hidden) > 0 and all(h > 0 for h in self.hidden), "network.hidden",
                 "needs positive layer sizes")
        _require(0 <= self.val_fraction < 1, "network.val_fraction", "must be in [0, 1)")
        _require(self.reached_threshold is None or 0 < self.reached_threshold < 1,
                 "network.reached_threshold", "must be in (0, 1) or null")
        _require(0 <= self.shuffle_others <= 1, "network.shuffle_others", "must be in [0, 1]")
        _require(0 <= self.colour_jitter < 1, "network.colour_jitter", "must be in [0, 1)")
        _require(0 <= self.distractors <= 1, "network.distractors", "must be in [0, 1]")
        _require(0 <= self.stage_shuffle <= 1, "network.stage_shuffle", "must be in [0, 1]")
        _require(self.reached_agreement >= 0, "network.reached_agreement", "must be >= 0")
        _require(self.reached_frames >= 1, "network.reached_frames", "must be >= 1")
        _require(self.stage_back_steps >= 1, "network.stage_back_steps", "must be >= 1")
        _require(self.height in HEIGHT_SOURCES, "network.height",
                 f"must be one of {HEIGHT_SOURCES}, not {self.height!r}")


@dataclass
class HeadConfig:
    """What the reaching nets output (``kind``): ``velocity`` (the paper: an action, plus a
    reached classifier) or ``pose`` (the relative bottleneck pose; action and reached test
    derived from it, see srlab/learning/learner.py). The pose is regressed through ``pose_transform``:
    ``linear`` (divided by ``pose_scale``, m, m, m, rad) or ``log`` (sign(x) log(1 + |x| /
    pose_scale): about linear within ``pose_scale`` of the bottleneck and logarithmic beyond,
    so a millimetre there weighs as much as centimetres far away)."""

    name: str = MISSING
    kind: str = "velocity"
    pose_scale: List[float] = field(default_factory=lambda: [0.1, 0.1, 0.1, 1.0])
    pose_transform: str = "linear"
    reached_sharpness: float = 8.0
    # Test time (unless network.reached_threshold is set): r_j fires above this probability.
    # For a pose head that is a margin: the estimate must lie within 1 - logit(p) / sharpness
    # of the tolerance (0.5: all of it; 0.9: 0.73 of it).
    reached_threshold: float = 0.5

    def __post_init__(self) -> None:
        _require(self.kind in ("velocity", "pose"), "head.kind",
                 f"must be 'velocity' or 'pose', got '{self.kind}'")
        _require(self.pose_transform in ("linear", "log"), "head.pose_transform",
                 f"must be 'linear' or 'log', got '{self.pose_transform}'")
        _require(len(self.pose_scale) == 4 and all(v > 0 for v in self.pose_scale),
                 "head.pose_scale", "needs four positive scales")
        _require(self.reached_sharpness > 0, "head.reached_sharpness", "must be > 0")
        _require(0 < self.reached_threshold < 1, "head.reached_threshold", "must be in (0, 1)")


@dataclass
class LoggerConfig:
    """Where metrics go: a Lightning logger class and its arguments (``_target_: null``: none).

    The run directory is passed as ``save_dir``; nothing is ever sent over the network.
    """

    _target_: Optional[str] = None
    name: str = MISSING
    kwargs: Dict[str, Any] = field(default_factory=dict)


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

    def __post_init__(self) -> None:
        _require(self.trajectories_per_stage > 0, "budget.trajectories_per_stage", "must be > 0")
        _require(self.epochs > 0, "budget.epochs", "must be > 0")
        _require(self.batch_size > 0, "budget.batch_size", "must be > 0")
        _require(self.eval_episodes > 0, "budget.eval_episodes", "must be > 0")
        _require(self.max_episode_steps is None or self.max_episode_steps > 0,
                 "budget.max_episode_steps", "must be > 0 or null")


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
        _require(0 < self.elevation_deg <= 90, "eval.lighting.elevation_deg", "must be in (0, 90]")
        _require(self.brightness >= 0, "eval.lighting.brightness", "must be >= 0")
        _require(self.headlight >= 0, "eval.lighting.headlight", "must be >= 0")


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

    def __post_init__(self) -> None:
        bad = [p for p in self.oracle if p not in ORACLE_PARTS]
        _require(not bad and len(set(self.oracle)) == len(self.oracle), "eval.oracle",
                 f"a list of distinct parts among {', '.join(ORACLE_PARTS)}, got {list(self.oracle)}")
        _require(self.episodes > 0, "eval.episodes", f"must be > 0, got {self.episodes}")
        _require(self.seed >= 0, "eval.seed", "must be >= 0")
        _require(self.videos >= 0, "eval.videos", "must be >= 0")
        _require(0 <= self.distractors <= 12, "eval.distractors",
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
    budget: Any = MISSING
    collector: Any = MISSING
    network: Any = MISSING
    head: Any = MISSING
    logger: Any = MISSING
    labels: LabelConfig = field(default_factory=LabelConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)

    def __post_init__(self) -> None:
        _require(self.phase in PHASES, "phase", f"unknown phase '{self.phase}'; one of {', '.join(PHASES)}")
        _require(self.seed >= 0, "seed", "must be >= 0")
        if self.data_from is not None:
            # (absolute, so that the run's record names it the same from any directory)
            self.data_from = str(Path(self.data_from).expanduser().resolve())


def register_configs() -> None:
    cs = ConfigStore.instance()
    cs.store(name="base_config", node=Config)
    cs.store(group="task", name="base_task", node=TaskConfig)
    cs.store(group="task", name="base_stack", node=StackTaskConfig)
    cs.store(group="robot", name="base_robot", node=RobotConfig)
    cs.store(group="budget", name="base_budget", node=BudgetConfig)
    cs.store(group="collector", name="base_collector", node=CollectorConfig)
    cs.store(group="collector", name="base_active", node=ActiveCollectorConfig)
    cs.store(group="network", name="base_network", node=NetworkConfig)
    cs.store(group="head", name="base_head", node=HeadConfig)
    cs.store(group="logger", name="base_logger", node=LoggerConfig)


register_configs()


def check_known_keys(cfg: DictConfig, prefix: str = "") -> None:
    """Refuse keys no schema declares: a ``+key=value`` override adds them silently, and a
    typo there (``+eval.episods=3``) would otherwise change nothing without a word."""
    schema = OmegaConf.get_type(cfg)
    if dataclasses.is_dataclass(schema):
        known = {f.name for f in dataclasses.fields(schema)}
        for key in cfg.keys():
            if key not in known:
                close = difflib.get_close_matches(str(key), sorted(known), n=1)
                hint = f"; did you mean {prefix}{close[0]}?" if close else ""
                raise ConfigError(f"{prefix}{key}: no such key in the schema{hint}")
    for key in cfg.keys():
        node = cfg._get_node(key)
        if isinstance(node, DictConfig) and not node._is_missing() and not node._is_none():
            check_known_keys(node, f"{prefix}{key}.")


def validate(cfg: DictConfig) -> Config:
    """Build the typed config; raises :class:`ConfigError` naming the first bad key."""
    check_known_keys(cfg)
    return OmegaConf.to_object(cfg)


def group_options(group: str) -> list[str]:
    """The selectable options of a config group (its YAML files)."""
    return sorted(p.stem for p in (CONF_DIR / group).glob("*.yaml"))


def compose_config(overrides: Optional[list[str]] = None) -> DictConfig:
    """Compose ``conf/config.yaml`` with overrides outside a Hydra app (envs, tools, tests)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    overrides = list(overrides or [])
    if GlobalHydra.instance().is_initialized():
        return compose(config_name="config", overrides=overrides)
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(config_name="config", overrides=overrides)
