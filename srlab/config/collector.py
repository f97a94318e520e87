"""The ``collector`` group: where Self-Replay's returns start (random and active)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Optional

from omegaconf import MISSING

from srlab.config.base import require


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
    # This share of the near starts turned by a further half turn (0: none, as before): the view
    # beside the bottleneck of a reach that arrives turned round, which the near range never
    # shows (insert's hole block and fork's holder change 10 and 45 pixels when turned round).
    near_flip_share: float = 0.0
    # This share of the near starts (0: none, as before) within +-near_turn_xy of the
    # bottleneck's x, y and 1 cm of its height, turned as far as the near range: a return that
    # turns in place. Returns that converge in position and yaw together only ever show the
    # bottleneck's view with its yaw already right (fork: 90% of frames within 4 mm of it
    # are within 2.4 degrees), so nothing teaches the nets a small turn seen from there.
    # 0.5 since 2026-12-17 (insert seed 1: 0.30 -> 0.95 at 24 epochs; fork needs the 48).
    near_turn_share: float = 0.5
    near_turn_xy: float = 0.003  # m, half extent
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
    # This share of the returns recorded under a key light of their own (domain randomisation;
    # srlab.sim.perturb.random_light): from any azimuth, at an elevation in light_elevation_deg,
    # its diffuse scaled by a factor in light_brightness and the headlight by one in
    # light_headlight, each uniform; the scene's own light again after the return. For a
    # moved light at test time (eval.lighting). 0: every frame under the scene's light (the
    # paper). null: the task's task.light_share (0 but for fork, 0.5).
    light_share: Optional[float] = None
    light_elevation_deg: List[float] = field(default_factory=lambda: [25.0, 90.0])
    light_brightness: List[float] = field(default_factory=lambda: [0.5, 1.8])
    light_headlight: List[float] = field(default_factory=lambda: [0.4, 1.2])

    def __post_init__(self) -> None:
        require(len(self.xy_range) == 2 and all(r >= 0 for r in self.xy_range),
                 "collector.xy_range", "needs two non-negative half extents (m)")
        require(0 < self.z_max <= 0.35, "collector.z_max", "must be in (0, 0.35] m")
        require(0 <= self.yaw_range_deg <= 360, "collector.yaw_range_deg", "must be in [0, 360]")
        require(self.yaw_distribution in ("uniform", "triangular"), "collector.yaw_distribution",
                 f"must be uniform or triangular, not {self.yaw_distribution!r}")
        require(self.max_steps_per_trajectory > 0, "collector.max_steps_per_trajectory",
                 "must be > 0")
        require(self.stop_position > 0, "collector.stop_position", "must be > 0")
        require(0 <= self.near_fraction <= 1, "collector.near_fraction", "must be in [0, 1]")
        require(self.near_xy >= 0 and self.near_z >= 0, "collector.near_xy",
                 "near-start ranges must be >= 0")
        require(self.near_yaw_deg is None or 0 <= self.near_yaw_deg <= 360,
                 "collector.near_yaw_deg", "must be in [0, 360] or null")
        require(0 <= self.near_flip_share <= 1, "collector.near_flip_share", "must be in [0, 1]")
        require(0 <= self.near_turn_share <= 1, "collector.near_turn_share", "must be in [0, 1]")
        require(0 <= self.near_turn_xy <= 0.02, "collector.near_turn_xy", "must be in [0, 0.02] m")
        require(0 <= self.near_z_below <= 0.03, "collector.near_z_below", "must be in [0, 0.03] m")
        require(self.interaction_end_starts >= 0, "collector.interaction_end_starts",
                 "must be >= 0")
        require(self.regrasps >= 0, "collector.regrasps", "must be >= 0")
        require(0 <= self.return_noise <= 2, "collector.return_noise", "must be in [0, 2]")
        require(0 <= self.regrasp_xy <= 0.02, "collector.regrasp_xy", "must be in [0, 0.02] m")
        require(0 <= self.regrasp_yaw_deg <= 45, "collector.regrasp_yaw_deg",
                 "must be in [0, 45]")
        require(self.frames_per_stage is None or self.frames_per_stage > 0,
                 "collector.frames_per_stage", "must be > 0 or null")
        require(self.light_share is None or 0 <= self.light_share <= 1, "collector.light_share",
                "must be in [0, 1] or null")
        for key, low, high in (("light_elevation_deg", 0, 90), ("light_brightness", 0, 5),
                               ("light_headlight", 0, 5)):
            span = getattr(self, key)
            require(len(span) == 2 and low <= span[0] <= span[1] <= high and span[1] > 0,
                    f"collector.{key}", f"needs [low, high] with {low} <= low <= high <= {high}")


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
        require(self.random_cycles >= 1, "collector.random_cycles", "must be >= 1")
        require(self.population >= 2, "collector.population", "must be >= 2")
        require(1 <= self.elites <= self.population, "collector.elites",
                 f"must be in [1, collector.population={self.population}]")
        require(self.iterations >= 1, "collector.iterations", "must be >= 1")
        require(self.returns_per_round >= 1, "collector.returns_per_round", "must be >= 1")
        require(self.error_threshold >= 0, "collector.error_threshold", "must be >= 0")
        require(self.epochs_per_round >= 1, "collector.epochs_per_round", "must be >= 1")
        require(self.max_rounds >= 1, "collector.max_rounds", "must be >= 1")
        require(0 < self.min_std <= 1, "collector.min_std", "must be in (0, 1]")
        require(self.error_metric in ("relative", "absolute"), "collector.error_metric",
                 f"must be relative or absolute, not {self.error_metric!r}")
        require(self.shuffled_views >= 0, "collector.shuffled_views", "must be >= 0")
        require(self.visits in ("return", "tour"), "collector.visits",
                 f"must be return or tour, not {self.visits!r}")
