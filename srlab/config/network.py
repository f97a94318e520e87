"""The ``network`` and ``head`` groups: the DSAE networks, their training and augmentation,
the test-time controller's thresholds, and what the reaching nets output."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional

from omegaconf import MISSING

from srlab.config.base import HEIGHT_SOURCES, INPUT_NORMS, REPLAY_AGREE, require

SELECTIONS = ("last", "near_error")
YAW_PRIORS = ("none", "turn_first", "half_turn", "turn_first+half_turn")


@dataclass
class NetworkConfig:
    """The networks and their training: a DSAE per net (the paper) or one shared encoder."""

    _target_: str = MISSING
    name: str = MISSING
    shared_encoder: bool = False
    # Every net's encoder: ``_target_`` and its settings; the module adds the keypoints
    # (task.keypoints) and the image size (robot.image_size).
    encoder: Dict[str, Any] = field(
        default_factory=lambda: {"_target_": "srlab.learning.networks.DSAE"})
    lr: float = 1e-3
    # constant (the paper's Adam) | cosine: decays to 1% of lr over the fit (srlab/learning/learner.py)
    lr_schedule: str = "constant"
    weight_decay: float = 0.0
    # The networks kept: an exponential moving average of the weights over training steps with
    # this decay (Lightning's EMAWeightAveraging; validation then scores the average). 0: off,
    # the last step's weights (the paper).
    ema_decay: float = 0.0
    # Which epoch's networks are kept: last (the paper) | near_error: the epoch with the lowest
    # val/near_error_mm (the reaching error on validation frames within 2 cm of the bottleneck).
    select: str = "last"
    # The final fit starts each stage's reach and reached nets from the active collector's
    # last-round networks of that stage (dataset/active_stage_<j>.pt, which the collection
    # then keeps), the stage net from scratch; false: every net from scratch (the paper), and
    # the collection deletes them. collector=active only.
    warm_start: bool = False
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
    # Test time: where each stage's bottleneck yaw is expected in the world (the demo's, its
    # reference object turned back to the placement's middle yaw), against the robot's own yaw
    # (kinematics); srlab/methods/controller.py. turn_first (default since 2026-12-17; on
    # eval.seed=2000 the same networks won 198 of 200 episodes of cup, fork, insert, cut,
    # stack and pan against 167, pan 2 -> 20): each stage first turns to the expected yaw,
    # until within yaw_prior_within_deg, before its yaw estimate is used | half_turn: of each
    # yaw estimate and its half turn the one nearer the expected yaw | turn_first+half_turn |
    # none: the estimate as it is (the paper). half_turn needs a pose head.
    yaw_prior: str = "turn_first"
    yaw_prior_within_deg: float = 15.0
    # Test time: the stage network's argmax runs only over stages up to the one after the last
    # replayed interaction (a stage is completed only by replaying it; going back stays free).
    stage_gate: bool = True
    # Test time: going back below the stage after the last replayed interaction needs the stage
    # network to name an earlier stage on this many control steps running (100: 5 s at 20 Hz;
    # 1: at once, the paper).
    stage_back_steps: int = 100
    # Test time: when r_j fires on a stage j that only that memory holds (the stage network
    # names an earlier one): back: no replay, back to the network's stage at once (a dropped
    # object noticed where its replay would start empty-handed) | held (default since
    # 2026-12-22, docs/results): back in a stage the demo entered holding an object, none in
    # the others (stack's second grasp, read as its first) | hold: no replay, the gripper stays
    # under pi_j and the memory counts on | none: replay j all the same (the paper).
    replay_agree: str = "held"
    # Test time: a stage the demo entered holding an object is not possible while the
    # gripper senses its hand empty: open, or closed to under this many mm per finger (the
    # held objects keep 4.6 to 19 mm; closed on nothing, 0); the controller is then in the
    # stage before it. 0: off (the image alone, the paper). 2 since 2026-12-18: fork and
    # hammer recover 19 and 18 of 20 disturbed episodes on eval.seed=2000 (0 before); every
    # clean episode of 7 runs of 7 tasks the same.
    grasp_check_mm: float = 2.0
    # Share of training frames in which the objects a stage is not about are erased and
    # pasted elsewhere (srlab.learning.augment.shuffle_others; masks from the simulator's
    # segmentation). 0 trains on the frames exactly as the paper does. 1.0 since 2026-12-18
    # (0.8 before): push seed 0 0.80 -> 1.00 on eval.seed=2000 (the other block no longer
    # pulls stage 0), fork seed 2 1.00 -> 1.00, cut seed 2 0.95 -> 0.85 (at stage 1, which has
    # no other objects: training noise).
    shuffle_others: float = 1.0
    # Every training frame's brightness, colour balance and a brightness ramp changed by up to
    # this fraction (srlab.learning.augment.jitter_colours): for a moved light. 0: off (the paper).
    colour_jitter: float = 0.0
    # Share of training frames given 1 to 4 flat shapes of any colour on the table (pixels
    # from the simulator's segmentation): for distractors. 0: off (the paper). 0.5 since
    # 2026-12-16: fork, hammer, cut and cup on eval.seed=2000 won 38 more of 80 episodes with
    # 4 distractors, 3 fewer clean.
    distractors: float = 0.5
    # What those shapes are (srlab.learning.augment.DISTRACTOR_STYLES): flat (ellipses and
    # rectangles of one colour, 3 to 14 pixels) | shaded (turned ellipses, boxes and bars 3 to
    # 24 pixels long, lit from one side, half with a highlight: closer to a real object's look).
    distractor_style: str = "flat"
    # Share of the stage net's training frames in which each group of objects that touch or
    # overlap is moved on its own (srlab.learning.augment.shuffle_groups): the one scene's
    # arrangement of the groups then tells no stage. 0: off (the paper).
    stage_shuffle: float = 0.0
    # The stage net sees the frame area-averaged by this factor (2, default since 2026-12-17:
    # 32x32 of the 64x64 frame, a quarter of its convolutions, a 2-stage step 0.57 of the
    # time; val/stage_acc 1.00 on fork and insert, 0.99 to 1.00 on 4-stage stack); 1: the frame
    # itself (the paper). Per-net encoders only (network=dsae_shared sets 1).
    stage_downsample: int = 2
    # What every net's input is normalised by (srlab.learning.networks.normalise_input):
    # channel_mean (each frame's channel means scaled to one value: a light made brighter,
    # dimmer or tinted divides out on the table) | chroma (each pixel divided by its
    # brightest channel: the shading of every surface under white lights divides out, the
    # colour stays) | chroma_luma (chroma times each pixel's brightness against the brightest
    # within 4 pixels: a hole darker than its block again, unchanged by a light where the two
    # face the same way) | none: as rendered (the paper). chroma_luma since 2026-12-18 (none
    # before): on eval.seed=2000, runs trained on the same data with each (cup, fork and cut
    # seed 0, cut with either grasp, insert seed 0, hammer seed 1), clean 116 of 120 with
    # both, 4 distractors 109 against 106, the moved light 92 against 80; push seed 1 (measured
    # after) lost 3 clean episodes, its stage net misnaming stage 1
    # (docs/results/2026-12-18_chroma-luma-the-default.md).
    input_norm: str = "chroma_luma"
    # The stage net's input norm, one of the same, or null: input_norm's (per-net encoders
    # only for another). none since 2026-12-18 (input_norm's before): on eval.seed=2000 push
    # seed 1 on the same data, clean / 4 distractors / moved light 17 / 15 / 14 -> 20 / 20 / 16
    # of 20, its stage_wrong failures gone (the chroma_luma stage net named stage 0 with
    # block 1 in its zone); push seed 0 19 of 20 clean with either
    # (docs/results/2026-12-18_the-stage-net-on-the-frame-as-rendered.md).
    stage_input_norm: Optional[str] = "none"

    def __post_init__(self) -> None:
        require(self.lr > 0, "network.lr", "must be > 0")
        require(self.lr_schedule in ("constant", "cosine"), "network.lr_schedule",
                 f"must be constant or cosine, not {self.lr_schedule!r}")
        require(self.weight_decay >= 0, "network.weight_decay", "must be >= 0")
        require(0 <= self.ema_decay < 1, "network.ema_decay", "must be in [0, 1)")
        require(self.select in SELECTIONS, "network.select",
                f"must be one of {SELECTIONS}, not {self.select!r}")
        require(self.select == "last" or self.val_fraction > 0, "network.select",
                "near_error needs validation frames (network.val_fraction > 0)")
        require(self.recon_weight >= 0, "network.recon_weight", "must be >= 0")
        require(self.reached_pos_weight > 0, "network.reached_pos_weight", "must be > 0")
        require(len(self.hidden) > 0 and all(h > 0 for h in self.hidden), "network.hidden",
                 "needs positive layer sizes")
        require(0 <= self.val_fraction < 1, "network.val_fraction", "must be in [0, 1)")
        require(self.reached_threshold is None or 0 < self.reached_threshold < 1,
                 "network.reached_threshold", "must be in (0, 1) or null")
        require(0 <= self.shuffle_others <= 1, "network.shuffle_others", "must be in [0, 1]")
        require(0 <= self.colour_jitter < 1, "network.colour_jitter", "must be in [0, 1)")
        require(0 <= self.distractors <= 1, "network.distractors", "must be in [0, 1]")
        require(self.distractor_style in ("flat", "shaded"), "network.distractor_style",
                f"must be flat or shaded, not {self.distractor_style!r}")
        require(0 <= self.stage_shuffle <= 1, "network.stage_shuffle", "must be in [0, 1]")
        require(self.stage_downsample >= 1, "network.stage_downsample", "must be >= 1")
        require(self.input_norm in INPUT_NORMS, "network.input_norm",
                f"must be one of {', '.join(INPUT_NORMS)}, not {self.input_norm!r}")
        require(self.stage_input_norm is None or self.stage_input_norm in INPUT_NORMS,
                "network.stage_input_norm",
                f"must be null or one of {', '.join(INPUT_NORMS)}, not {self.stage_input_norm!r}")
        require(self.stage_input_norm in (None, self.input_norm) or not self.shared_encoder,
                "network.stage_input_norm", "needs per-net encoders (network=dsae)")
        require(not (self.warm_start and self.shared_encoder), "network.warm_start",
                "needs per-net encoders (network=dsae): a shared encoder has no stage's nets")
        require(self.stage_downsample == 1 or not self.shared_encoder, "network.stage_downsample",
                "needs per-net encoders (network=dsae)")
        require(self.reached_agreement >= 0, "network.reached_agreement", "must be >= 0")
        require(self.reached_frames >= 1, "network.reached_frames", "must be >= 1")
        require(self.stage_back_steps >= 1, "network.stage_back_steps", "must be >= 1")
        require(0 <= self.grasp_check_mm <= 20, "network.grasp_check_mm", "must be in [0, 20]")
        require(self.replay_agree in REPLAY_AGREE, "network.replay_agree",
                f"must be one of {', '.join(REPLAY_AGREE)}, not {self.replay_agree!r}")
        require(self.yaw_prior in YAW_PRIORS, "network.yaw_prior",
                f"must be one of {YAW_PRIORS}, not {self.yaw_prior!r}")
        require(0 < self.yaw_prior_within_deg < 90, "network.yaw_prior_within_deg",
                "must be in (0, 90)")
        require(self.height in HEIGHT_SOURCES, "network.height",
                 f"must be one of {HEIGHT_SOURCES}, not {self.height!r}")


@dataclass
class HeadConfig:
    """What the reaching nets output: ``_target_`` a :class:`srlab.learning.heads.ReachHead`
    (built by the training module with the scalings it trains under), and the test-time
    controller's firing threshold."""

    _target_: str = MISSING
    name: str = MISSING
    # Test time (unless network.reached_threshold is set): r_j fires above this probability.
    # For a pose head that is a margin: the estimate must lie within 1 - logit(p) / sharpness
    # of the tolerance (0.5: all of it; 0.9: 0.73 of it).
    reached_threshold: float = 0.5

    def __post_init__(self) -> None:
        require(0 < self.reached_threshold < 1, "head.reached_threshold", "must be in (0, 1)")

    def node(self) -> dict:
        """The head's constructor node: ``_target_`` and its own settings."""
        return {k: v for k, v in dataclasses.asdict(self).items()
                if k not in ("name", "reached_threshold")}


@dataclass
class PoseHeadConfig(HeadConfig):
    """The pose head (:class:`srlab.learning.heads.PoseHead`): the pose is regressed through
    ``pose_transform``: ``linear`` (divided by ``pose_scale``, m, m, m, rad) or ``log``
    (sign(x) log(1 + |x| / pose_scale): about linear within ``pose_scale`` of the bottleneck and
    logarithmic beyond, so a millimetre there weighs as much as centimetres far away)."""

    pose_scale: List[float] = field(default_factory=lambda: [0.1, 0.1, 0.1, 1.0])
    pose_transform: str = "linear"
    reached_sharpness: float = 8.0

    def __post_init__(self) -> None:
        super().__post_init__()
        require(self.pose_transform in ("linear", "log"), "head.pose_transform",
                 f"must be 'linear' or 'log', got '{self.pose_transform}'")
        require(len(self.pose_scale) == 4 and all(v > 0 for v in self.pose_scale),
                 "head.pose_scale", "needs four positive scales")
        require(self.reached_sharpness > 0, "head.reached_sharpness", "must be > 0")
