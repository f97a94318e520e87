"""The ``method`` group: what a run collects, trains and evaluates (``srlab.methods``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

from omegaconf import MISSING

from srlab.config.base import require

FLOWS = ("dis", "farneback")
GOAL_BACKGROUNDS = ("fill", "keep")
SERVO_HEIGHTS = ("fit", "demo")


@dataclass
class MethodConfig:
    """A method: its class (a :class:`srlab.methods.method.Method`) and its name in results."""

    _target_: str = MISSING
    name: str = MISSING


@dataclass
class ServoConfig(MethodConfig):
    """A one-demo servoing baseline (srlab/methods/servo.py): per stage, servo on the demo's
    bottleneck image until the estimated offset is inside the thresholds, then replay."""

    # The proportional law on the estimated offset (1/s), as the collector's labels.gain_*.
    gain_linear: float = 4.0
    gain_yaw: float = 3.0
    # Replay once the estimated offset is within these (m, deg); null: the task's reached
    # tolerance (task.reached_position, task.reached_yaw_deg).
    reached_position: Optional[float] = None
    reached_yaw_deg: Optional[float] = None
    # A stage not reached in this many control steps is replayed where the gripper is.
    max_steps_per_stage: int = 200
    # The 64x64 wrist images are upsampled this many times before flow or keypoints.
    upsample: int = 4

    def __post_init__(self) -> None:
        require(self.gain_linear > 0, "method.gain_linear", "must be > 0")
        require(self.gain_yaw > 0, "method.gain_yaw", "must be > 0")
        require(self.reached_position is None or self.reached_position > 0,
                 "method.reached_position", "must be > 0 or null")
        require(self.reached_yaw_deg is None or self.reached_yaw_deg > 0,
                 "method.reached_yaw_deg", "must be > 0 or null")
        require(self.max_steps_per_stage > 0, "method.max_steps_per_stage", "must be > 0")
        require(1 <= self.upsample <= 8, "method.upsample", "must be in [1, 8]")


@dataclass
class FlowControlConfig(ServoConfig):
    """FlowControl (srlab/methods/flowcontrol.py): dense flow, depth, a robust rigid fit."""

    flow: str = "dis"
    # The demo frame's pixels off the mark: fill (painted the table's colour) | keep.
    goal_background: str = "fill"
    ransac_iterations: int = 64
    inlier_distance: float = 0.005  # m
    refinements: int = 2
    # A flow vector whose ends differ more in colour (RGB distance, 0..441) is dropped.
    max_colour_difference: float = 40.0
    # Fewer correspondences with depth, or a smaller inlier fraction: lost.
    min_points: int = 16
    min_inlier_fraction: float = 0.3
    # Where the offset's z comes from: fit (the flow and depth) | demo (the demo's height
    # against the gripper's own, kinematics; FlowControl's code).
    height: str = "fit"

    def __post_init__(self) -> None:
        super().__post_init__()
        require(self.flow in FLOWS, "method.flow", f"one of {', '.join(FLOWS)}, got {self.flow!r}")
        require(self.goal_background in GOAL_BACKGROUNDS, "method.goal_background",
                 f"one of {', '.join(GOAL_BACKGROUNDS)}, got {self.goal_background!r}")
        require(self.ransac_iterations > 0, "method.ransac_iterations", "must be > 0")
        require(self.inlier_distance > 0, "method.inlier_distance", "must be > 0")
        require(self.refinements >= 0, "method.refinements", "must be >= 0")
        require(self.max_colour_difference > 0, "method.max_colour_difference", "must be > 0")
        require(self.min_points >= 3, "method.min_points", "must be >= 3")
        require(0 <= self.min_inlier_fraction <= 1, "method.min_inlier_fraction",
                 "must be in [0, 1]")
        require(self.height in SERVO_HEIGHTS, "method.height",
                 f"one of {', '.join(SERVO_HEIGHTS)}, got {self.height!r}")


@dataclass
class SiftConfig(ServoConfig):
    """SIFT servoing (srlab/methods/sift.py): keypoint matches, a robust similarity fit."""

    # The demo frame's keypoints only on the operator's mark (the reference object).
    mark: bool = True
    mark_margin: int = 2  # pixels round the mark (of the 64x64 image)
    ratio: float = 0.8  # Lowe's ratio test
    ransac_threshold: float = 1.0  # pixels of the 64x64 image
    # Fewer ratio-test matches or RANSAC inliers: lost.
    min_matches: int = 3

    def __post_init__(self) -> None:
        super().__post_init__()
        require(self.mark_margin >= 0, "method.mark_margin", "must be >= 0")
        require(0 < self.ratio <= 1, "method.ratio", "must be in (0, 1]")
        require(self.ransac_threshold > 0, "method.ransac_threshold", "must be > 0")
        require(self.min_matches >= 2, "method.min_matches", "must be >= 2")


@dataclass
class BCConfig(MethodConfig):
    """Behavioural cloning (srlab/methods/bc.py): ``demos`` operator demonstrations of the
    whole task, each from a scene configuration of its own, and one network trained on them
    to map the wrist image to the action. The network's architecture and optimiser are the
    ``network`` group's (its encoder, hidden, lr, lr_schedule, weight_decay, recon_weight)."""

    # The paper's BC-1 and BC-20 (Table 1); results name the method bc_<demos>.
    demos: int = 20
    # Share of the demos held out for validation, whole demos (none while fewer than one
    # demo's worth: BC-1 trains on its one demo).
    val_fraction: float = 0.1
    # A demo the operator fails is set up again in a new configuration, at most this often.
    max_attempts: int = 3

    def __post_init__(self) -> None:
        require(self.demos >= 1, "method.demos", f"must be >= 1, got {self.demos}")
        require(0 <= self.val_fraction < 1, "method.val_fraction",
                 f"must be in [0, 1), got {self.val_fraction}")
        require(self.max_attempts >= 1, "method.max_attempts",
                 f"must be >= 1, got {self.max_attempts}")


@dataclass
class RILConfig(BCConfig):
    """Relay Imitation Learning (srlab/methods/ril.py): BC's ``demos``, a high level that
    proposes subgoals towards a goal image and a low level that acts towards them, trained
    with relay relabelling. Results name it ril_<demos>."""

    # The high level proposes a subgoal every this many control steps (Gupta et al.'s H).
    replan_every: int = 30
    # The low level's relabelling window W_l (control steps ahead).
    low_window: int = 30
    # The high level's window W_h; null: to the end of the demo.
    high_window: Optional[int] = None

    def __post_init__(self) -> None:
        super().__post_init__()
        require(self.replan_every >= 1, "method.replan_every",
                f"must be >= 1, got {self.replan_every}")
        require(self.low_window >= 1, "method.low_window", f"must be >= 1, got {self.low_window}")
        require(self.high_window is None or self.high_window >= 1, "method.high_window",
                f"must be >= 1 or null, got {self.high_window}")


@dataclass
class LMPConfig(BCConfig):
    """Latent Motor Plans (srlab/methods/lmp.py): BC's ``demos``, a plan recogniser and
    proposer and a plan-conditioned policy towards a goal image. Results name it lmp_<demos>."""

    # Lynch et al.'s kappa: training windows of this many control steps, replanning as often.
    window: int = 32
    # The window is read every this many steps (a 2-core CPU's share of Lynch et al.'s all).
    stride: int = 4
    # The latent plan's dimensions and the KL's weight (beta < 1 keeps the plan in use).
    latent: int = 16
    beta: float = 0.01

    def __post_init__(self) -> None:
        super().__post_init__()
        require(self.stride >= 1, "method.stride", f"must be >= 1, got {self.stride}")
        require(self.window >= self.stride and self.window % self.stride == 0, "method.window",
                f"must be a multiple of method.stride ({self.stride}), got {self.window}")
        require(self.latent >= 1, "method.latent", f"must be >= 1, got {self.latent}")
        require(self.beta >= 0, "method.beta", f"must be >= 0, got {self.beta}")


@dataclass
class DDPGfDConfig(MethodConfig):
    """DDPG from demonstrations (srlab/methods/ddpgfd.py; Vecerik et al. 2017, Nair et al.
    2018): the run's one demo in a demo buffer, then ``exploration_s`` robot seconds of RL in
    simulation with a sparse success reward, each episode from an automatic reset that counts
    as a person's. The DSAE encoders and hidden layers are the ``network`` group's."""

    # Robot seconds of exploration (the paper's "around 30 minutes"), at robot.control_hz.
    exploration_s: float = 1800.0
    # Control steps per exploration episode; null: a test episode's (task.max_episode_steps,
    # capped by budget.max_episode_steps).
    episode_steps: Optional[int] = None
    # Control steps of exploration per Lightning epoch: a checkpoint (and the replay's new
    # transitions on disk) after each.
    epoch_steps: int = 1000
    # One gradient update of actor and critic every this many control steps, on this many
    # transitions, this share of them from the demo buffer.
    update_every: int = 5
    batch_size: int = 32
    demo_fraction: float = 0.25
    gamma: float = 0.99
    # n-step returns (Vecerik et al.'s n = 10), their TD loss weighted beside the 1-step one.
    n_step: int = 10
    n_step_weight: float = 1.0
    # Soft target updates: target <- (1 - tau) target + tau online, after every update.
    tau: float = 0.005
    actor_lr: float = 1e-4
    critic_lr: float = 1e-3
    # The actor's loss: q_weight * -Q(s, pi(s)) + bc_weight * the demo's behaviour-cloning
    # loss, kept only where Q(s, a_demo) > Q(s, pi(s)) when q_filter (Nair et al.).
    q_weight: float = 1e-3
    bc_weight: float = 1.0
    q_filter: bool = True
    # Gaussian exploration noise on the actor's [-1, 1] action (std, fractions of the limits).
    noise_std: float = 0.2

    def __post_init__(self) -> None:
        require(self.exploration_s > 0, "method.exploration_s",
                f"must be > 0 (robot seconds), got {self.exploration_s}")
        require(self.episode_steps is None or self.episode_steps >= 1, "method.episode_steps",
                f"must be >= 1 or null, got {self.episode_steps}")
        require(self.update_every >= 1, "method.update_every",
                f"must be >= 1, got {self.update_every}")
        require(self.epoch_steps >= self.update_every, "method.epoch_steps",
                f"must be >= method.update_every ({self.update_every}), got {self.epoch_steps}")
        require(self.batch_size >= 2, "method.batch_size", f"must be >= 2, got {self.batch_size}")
        require(0 < self.demo_fraction <= 1, "method.demo_fraction",
                f"must be in (0, 1], got {self.demo_fraction}")
        require(0 < self.gamma <= 1, "method.gamma", f"must be in (0, 1], got {self.gamma}")
        require(self.n_step >= 1, "method.n_step", f"must be >= 1, got {self.n_step}")
        require(self.n_step_weight >= 0, "method.n_step_weight",
                f"must be >= 0, got {self.n_step_weight}")
        require(0 < self.tau <= 1, "method.tau", f"must be in (0, 1], got {self.tau}")
        require(self.actor_lr > 0, "method.actor_lr", f"must be > 0, got {self.actor_lr}")
        require(self.critic_lr > 0, "method.critic_lr", f"must be > 0, got {self.critic_lr}")
        require(self.q_weight >= 0, "method.q_weight", f"must be >= 0, got {self.q_weight}")
        require(self.bc_weight >= 0, "method.bc_weight", f"must be >= 0, got {self.bc_weight}")
        require(self.noise_std >= 0, "method.noise_std", f"must be >= 0, got {self.noise_std}")
