"""The test-time controller: every control step, from one wrist image,

    stage j = argmax n(o);  if r_j(o): replay A_j  else: execute pi_j(o).

With ``height="demo"`` the bottleneck's height comes from the demo instead of the image: every
object stands on the table, so each stage's bottleneck is at the height the demo's was, and
the robot knows its own height (kinematics) as a real arm does; pi_j and r_j then judge only
the horizontal offset and the yaw (``policy.predict(image, dz)``).

The stage is re-predicted every step, so a dropped object sends the robot back a stage. With
``stage_gate`` the argmax runs only over the stages the robot can be in: none beyond the one
after the last interaction it replayed, since a stage is only ever completed by replaying its
interaction (going back stays free). With ``back_steps`` > 1 the controller also remembers
what it replayed: it stays in the stage after its last replayed interaction until the stage
network has named an earlier stage on that many control steps running (a dropped object
still sends it back, one misread frame does not).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from srlab.config import HEIGHT_SOURCES
from srlab.demonstration.demo import Demo
from srlab.evaluation.policy import Act, Observation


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
    bottleneck reached. Subclasses give ``demo``, ``reset()``, ``decide(image, height)`` (a
    :class:`Decision`), ``interaction(stage)`` and ``replayed(stage)``."""

    def act(self, observation: Observation) -> Act:
        d = self.decide(observation.wrist, height=float(observation.pose[2]))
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
                 back_steps: int = 1):
        """``agreement_distance`` (m): if set, r_j fires only while pi_j agrees the bottleneck
        is that close (its unsaturated command is gain * distance). ``reached_frames``: the
        replay starts only once r_j has said "reached" on that many control steps running,
        the gripper still creeping under pi_j meanwhile (1: at once, as in the paper).
        ``stage_gate``: see the module; call :meth:`reset` at the start of every episode and
        :meth:`replayed` after every replayed interaction. ``height``: "learned" (the
        paper: from the image) or "demo" (see the module; :meth:`decide` then needs the
        gripper's height). ``back_steps``: see the module (1: the stage network alone, the
        paper)."""
        if back_steps < 1:
            raise ValueError(f"back_steps must be at least 1, got {back_steps}")
        if height not in HEIGHT_SOURCES:
            raise ValueError(f"height must be one of {HEIGHT_SOURCES}, got {height!r}")
        self.height = height
        self.policy = policy
        self.reached_frames = reached_frames
        self.stage_gate = stage_gate
        self.back_steps = back_steps
        self.agreement_distance = agreement_distance
        self.gain_linear = gain_linear
        self.demo = demo
        self.limits = np.asarray(limits, float)
        self.threshold = reached_threshold
        # Reaching keeps the grip the operator had at each bottleneck (open before a grasp,
        # closed while carrying).
        self.grips = [float(a[0][4]) for a in demo.interaction_actions]
        self.reset()

    def reset(self) -> None:
        """A new episode: nothing has been replayed yet."""
        self.furthest = 0  # the highest stage the robot can be in this episode
        self.expected = 0  # the stage after the last replayed interaction
        self.back = 0  # control steps running that the stage network named an earlier one
        self.streak = (None, 0)  # (stage, control steps running that r_stage said reached)

    def replayed(self, stage: int) -> None:
        """``stage``'s interaction was just replayed: the next stage becomes possible."""
        self.furthest = max(self.furthest, stage + 1)
        self.expected, self.back = stage + 1, 0
        self.streak = (None, 0)

    def decide(self, image: np.ndarray, height: float | None = None) -> Decision:
        """``height``: the gripper's height (m, world frame), used with ``height="demo"``."""
        out = self.predict(image, height)
        return self.decision(out, self.stage_of(out))

    def predict(self, image: np.ndarray, height: float | None = None) -> dict:
        """The networks' output for ``image``, the bottleneck heights put in if so configured."""
        if self.height == "learned":
            return self.policy.predict(image)
        if height is None:
            raise ValueError("height='demo' needs the gripper's height at every step")
        return self.policy.predict(image, dz=self.demo.bottleneck_poses[:, 2] - height)

    def stage_of(self, out: dict) -> int:
        """The stage the networks' output ``out`` (of ``policy.predict``) says, gated and
        remembered; call once per control step."""
        probs = out["stage_probs"][0]
        j = int(np.argmax(probs[: self.furthest + 1] if self.stage_gate else probs))
        if j >= self.expected:
            self.back = 0
            return j
        self.back += 1
        if self.back < self.back_steps:
            return self.expected
        self.expected, self.back = j, 0  # back a stage: from here the network leads again
        return j

    def decision(self, out: dict, j: int) -> Decision:
        """What stage ``j``'s reaching and reached networks say in ``out``."""
        reached_prob = float(out["reached_prob"][0, j])
        velocity = np.clip(out["action"][0, j], -1, 1) * self.limits
        reached = reached_prob > self.threshold
        if reached and self.agreement_distance is not None:
            reached = np.linalg.norm(velocity[:3]) / self.gain_linear < self.agreement_distance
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
