"""The test-time controller: every control step, from one wrist image,

    stage j = argmax n(o);  if r_j(o): replay A_j  else: execute pi_j(o).

With ``height="demo"`` the bottleneck's height comes from the demo instead of the image: every
object stands on the table, so each stage's bottleneck is at the height the demo's was, and
the robot knows its own height (kinematics) as a real arm does; pi_j and r_j then judge only
the horizontal offset and the yaw (``policy.predict(image, dz)``).

With ``yaw_centres`` (the yaw prior) the controller knows where each stage's bottleneck yaw
is expected in the world: the demo's, as if the stage's reference object had stood at the
placement's middle yaw (:func:`expected_yaws`); the robot knows its own yaw (kinematics). A
test placement turns an object by at most half of ``task.placement.yaw_range_deg`` from there
(60 degrees). Two uses, either or both:

- ``turn_first``: each stage's reach first turns to the expected yaw (the yaw estimate
  replaced by it) until the gripper has come within ``within`` of it, and only then uses the
  networks' estimate. A stage after a grasp can begin turned by up to 120 degrees from its
  bottleneck, further than the collector's starts ever turned (75), where the networks read
  the scene wrongly, often the wrong way round: they then arrive turned by 180 degrees
  (insert's keyed hole changes 10 wrist pixels turned round, fork's holder 45).
- ``half_turn``: of each yaw estimate and its half turn the one nearer the expected yaw (a
  reading turned round puts the bottleneck at least 120 degrees from it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from srlab.config import HEIGHT_SOURCES, REPLAY_AGREE
from srlab.demonstration.demo import Demo
from srlab.evaluation.policy import Act, Observation
from srlab.sim.geometry import wrap_angle


def expected_yaws(task, demo: Demo) -> np.ndarray:
    """(S,) world yaw (rad) where each stage's bottleneck is expected: the demo's bottleneck
    yaw less its reference object's turn in the demo's placement (the placement's yaws are
    drawn about 0). A reference the placement does not move keeps the demo's yaw."""
    if task.cfg.placement.yaw_range_deg / 2 >= 90:
        raise ValueError(f"network.yaw_prior: task.placement.yaw_range_deg="
                         f"{task.cfg.placement.yaw_range_deg:g} turns objects a quarter turn "
                         "or more, so a half turn cannot be told from the placement")
    turns = [float(demo.placement[s.reference][3]) if s.reference in demo.placement else 0.0
             for s in task.stages]
    return wrap_angle(demo.bottleneck_poses[:, 3] - np.asarray(turns))


@dataclass
class Decision:
    stage: int
    reached: bool
    velocity: np.ndarray  # (4,) gripper frame, m/s and rad/s
    grip: float  # the grip the demo held at this stage's bottleneck
    stage_prob: float
    reached_prob: float


class StagedReplay:
    """:meth:`act` (the :class:`srlab.evaluation.policy.Policy` step) for a controller that
    decides a stage every control step and replays that stage's interaction once it judges the
    bottleneck reached. Subclasses give ``demo``, ``reset()``, ``decide(image, height, yaw)`` (a
    :class:`Decision`), ``interaction(stage)`` and ``replayed(stage)``."""

    def sense(self, observation: Observation) -> None:
        """What the controller takes from ``observation`` besides the image, height and yaw
        (called before every :meth:`decide`); nothing by default."""

    def act(self, observation: Observation) -> Act:
        self.sense(observation)
        d = self.decide(observation.wrist, height=float(observation.pose[2]),
                        yaw=float(observation.pose[3]))
        info = {"stage_prob": d.stage_prob, "reached_prob": d.reached_prob}
        if not d.reached:
            return Act(np.append(d.velocity, d.grip), stage=d.stage, info=info)
        actions = self.interaction(d.stage)
        self.replayed(d.stage)  # (nothing is decided again before these actions have run)
        return Act(actions, stage=d.stage, replay=True,
                   done=d.stage == self.demo.num_stages - 1, info=info)


class SelfReplayController(StagedReplay):
    """``policy.predict(image)`` gives stage_probs (1, S), action (1, S, 4), reached_prob (1, S)."""

    def __init__(self, policy, demo: Demo, limits: np.ndarray, reached_threshold: float = 0.5,
                 agreement_distance: float | None = None, gain_linear: float = 1.0,
                 stage_gate: bool = False, reached_frames: int = 1, height: str = "learned",
                 back_steps: int = 1, yaw_centres: np.ndarray | None = None,
                 turn_first: bool = False, within: float = np.radians(15),
                 half_turn: bool = False, replay_agree: str = "none",
                 grasp_check: float = 0.0):
        """``agreement_distance`` (m): if set, r_j fires only while pi_j agrees the bottleneck
        is that close (its unsaturated command is gain * distance). ``reached_frames``: the
        replay starts only once r_j has said "reached" on that many control steps running,
        the gripper still creeping under pi_j meanwhile (1: at once, as in the paper).
        ``stage_gate``: see the module; call :meth:`reset` at the start of every episode and
        :meth:`replayed` after every replayed interaction. ``height``: "learned" (the
        paper: from the image) or "demo" (see the module; :meth:`decide` then needs the
        gripper's height). ``back_steps``: see the module (1: the stage network alone, the
        paper). ``yaw_centres`` (S,) rad: the yaw prior (see the module; :meth:`decide` then
        needs the gripper's yaw); None: the estimates as they are (the paper).
        ``turn_first``, ``within`` (rad), ``half_turn``: see the module. ``replay_agree``: what
        happens when r_j fires on a stage j that only the stage memory holds (the stage network
        names an earlier one): "none" replays j all the same (the memory's stage is the stage);
        "hold" does not replay, the gripper stays under pi_j and the memory counts on; "back"
        does not replay and goes back to the network's stage at once (a dropped object is
        noticed where the replay would have started empty-handed); "held" does as "back" in a
        stage the demo entered holding an object and as "none" in the others (where no object
        can have been dropped, e.g. stack's second block's grasp, whose view the stage network
        can take for the first's). ``grasp_check`` (m): if
        > 0, a stage the demo entered holding an object is not possible while the gripper
        senses its hand empty (open, or closed to under this opening per finger; :meth:`sense`):
        the controller is then in the stage before it (0: off, the image alone)."""
        if back_steps < 1:
            raise ValueError(f"back_steps must be at least 1, got {back_steps}")
        if replay_agree not in REPLAY_AGREE:
            raise ValueError(f"replay_agree must be one of {REPLAY_AGREE}, got {replay_agree!r}")
        if height not in HEIGHT_SOURCES:
            raise ValueError(f"height must be one of {HEIGHT_SOURCES}, got {height!r}")
        self.height = height
        self.policy = policy
        self.reached_frames = reached_frames
        self.stage_gate = stage_gate
        self.back_steps = back_steps
        self.replay_agree = replay_agree
        self.grasp_check = float(grasp_check)
        # per stage: whether the demo entered it holding an object (unknown: no check)
        held = getattr(demo, "held", None)
        entered = [bool(h) for h in held] if held is not None else None
        self.holds = entered if grasp_check > 0 else None
        # per stage: whether r_j replays only while the stage network names j too
        # (replay_agree; "held" without a demo's ``held``: every stage, as "back")
        self.needs_agreement = [replay_agree in ("hold", "back") or (
            replay_agree == "held" and (entered is None or entered[s]))
            for s in range(len(demo.interaction_actions))]
        self.agreement_distance = agreement_distance
        self.gain_linear = gain_linear
        self.demo = demo
        self.limits = np.asarray(limits, float)
        self.threshold = reached_threshold
        self.yaw_centres = None if yaw_centres is None else np.asarray(yaw_centres, float)
        self.turn_first, self.within, self.half_turn = turn_first, float(within), half_turn
        # Reaching keeps the grip the operator had at each bottleneck (open before a grasp,
        # closed while carrying).
        self.grips = [float(a[0][4]) for a in demo.interaction_actions]
        self.reset()

    def reset(self) -> None:
        """A new episode: nothing has been replayed yet."""
        self.furthest = 0  # the highest stage the robot can be in this episode
        self.expected = 0  # the stage after the last replayed interaction
        self.back = 0  # control steps running that the stage network named an earlier one
        self.named = 0  # the stage the stage network named on the last step (gated)
        self.empty = False  # the gripper senses its hand empty (grasp_check)
        self.streak = (None, 0)  # (stage, control steps running that r_stage said reached)
        # per stage: whether its yaw estimate is used yet (turn_first: once the gripper turned
        # to within ``within`` of the expected yaw)
        self.trusted = np.full(len(self.grips), not self.turn_first)
        self.centre = None  # the last step's expected yaws in the gripper frame

    def sense(self, observation: Observation) -> None:
        """With ``grasp_check``: whether the hand is empty, from the gripper's own sensing."""
        if self.holds is not None and observation.fingers is not None:
            self.empty = not observation.closed or observation.fingers < self.grasp_check

    def replayed(self, stage: int) -> None:
        """``stage``'s interaction was just replayed: the next stage becomes possible."""
        self.furthest = max(self.furthest, stage + 1)
        self.expected, self.back = stage + 1, 0
        self.streak = (None, 0)

    def decide(self, image: np.ndarray, height: float | None = None,
               yaw: float | None = None) -> Decision:
        """``height``, ``yaw``: the gripper's height (m) and yaw (rad) in the world frame, used
        with ``height="demo"`` and with ``yaw_centres``."""
        out = self.predict(image, height, yaw)
        return self.decision(out, self.stage_of(out))

    def predict(self, image: np.ndarray, height: float | None = None,
                yaw: float | None = None) -> dict:
        """The networks' output for ``image``, the bottleneck heights and the half-turn prior
        put in if so configured."""
        known = {}
        if self.height == "demo":
            if height is None:
                raise ValueError("height='demo' needs the gripper's height at every step")
            known["dz"] = self.demo.bottleneck_poses[:, 2] - height
        if self.yaw_centres is not None:
            if yaw is None:
                raise ValueError("the yaw prior needs the gripper's yaw at every step")
            self.centre = wrap_angle(self.yaw_centres - yaw)
            known["yaw_prior"] = (self.centre, self.trusted.copy(), self.half_turn)
        return self.policy.predict(image, **known)

    def stage_of(self, out: dict) -> int:
        """The stage the networks' output ``out`` (of ``policy.predict``) says, gated and
        remembered; call once per control step."""
        probs = out["stage_probs"][0]
        j = int(np.argmax(probs[: self.furthest + 1] if self.stage_gate else probs))
        self.named = j
        if j >= self.expected:
            self.back = 0
        else:
            self.back += 1
            if self.back < self.back_steps:
                j = self.expected
            else:
                self.expected, self.back = j, 0  # back a stage: the network leads again
        if self.empty and self.holds[j]:  # (grasp_check) nothing in the hand to go on with
            while j > 0 and self.holds[j]:
                j -= 1
            self.expected, self.back = min(self.expected, j), 0
        return j

    def decision(self, out: dict, j: int) -> Decision:
        """What stage ``j``'s reaching and reached networks say in ``out``; call once per
        control step, after :meth:`predict`."""
        if self.centre is not None and abs(self.centre[j]) <= self.within:
            self.trusted[j] = True  # (from the next step on)
        reached_prob = float(out["reached_prob"][0, j])
        velocity = np.clip(out["action"][0, j], -1, 1) * self.limits
        reached = reached_prob > self.threshold
        if reached and self.agreement_distance is not None:
            reached = np.linalg.norm(velocity[:3]) / self.gain_linear < self.agreement_distance
        if reached and self.named < j and self.needs_agreement[j]:
            reached = False  # only the memory says j: no replay
            if self.replay_agree != "hold":
                self.expected, self.back = self.named, 0
        if self.reached_frames > 1:
            stage, count = self.streak
            count = count + 1 if reached and stage == j else int(reached)
            self.streak = (j, count)
            reached = count >= self.reached_frames
        return Decision(stage=j, reached=bool(reached), velocity=velocity,
                        grip=self.grips[j], stage_prob=float(out["stage_probs"][0, j]),
                        reached_prob=reached_prob)

    def interaction(self, stage: int) -> np.ndarray:
        """(T, 5) the demo's recorded interaction actions of ``stage``, replayed open-loop."""
        return self.demo.interaction_actions[stage]
