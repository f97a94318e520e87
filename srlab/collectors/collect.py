"""Self-Replay collection: after one demo and one reset, the robot gathers its own data.

For each stage j in turn: from start poses around the bottleneck ``s_b,j`` the gripper returns
to it under the reaching controller, every control step recorded as ``(o_t, s_e,t, s_b,j, j)``;
then it goes to ``s_b,j`` and replays the demo's interaction ``A_j``, which really changes the
scene, and moves on to stage j+1.
"""

from __future__ import annotations

import logging
import math
from contextlib import nullcontext

import numpy as np

from srlab.config import CollectorConfig, LabelConfig
from srlab.data.dataset import DatasetError, TrajectoryStore, pack_segments
from srlab.demonstration.demo import Demo, reconstruct_held
from srlab.demonstration.oracle import oracle_stage
from srlab.learning.labels import reach_velocity, relative_bottleneck, velocity_limits
from srlab.seeding import COLLECT, LIGHTS, REGRASP, RETURN_NOISE, generator
from srlab.sim.geometry import compose, wrap_angle
from srlab.sim.perturb import lighting, random_light
from srlab.sim.robot import GRIPPER
from srlab.sim.task import reversed_actions

log = logging.getLogger(__name__)


class CollectionError(DatasetError):
    """Collection cannot go on in this scene (the trajectories so far are kept)."""


def object_groups(task, robot) -> list[list[str]]:
    """The placed objects in groups that touch or overlap (their placement discs, which
    start apart: a block pushed onto a painted zone, a cup on its plate), transitively,
    leaving out the gripper's (what it holds and what touches that): what
    :func:`srlab.learning.augment.shuffle_groups` moves as one. A group keeps what an
    interaction made; where the groups stand relative to each other is what the one
    scene never varies."""
    objects = task.objects
    names = [o.body for o in objects]
    xy = {o.body: robot.body_pose(o.body)[:2] for o in objects}
    overlapping = {(a.body, b.body) for i, a in enumerate(objects) for b in objects[i + 1:]
                   if np.linalg.norm(xy[a.body] - xy[b.body]) < a.radius + b.radius}
    # (one pass over the contacts: this runs for every recorded frame)
    touching = robot.touching_pairs(names)
    group = {n: {n} for n in [*names, GRIPPER]}
    for a, b in touching | overlapping:
        if group[a] is not group[b]:
            merged = group[a] | group[b]
            for n in merged:
                group[n] = merged
    out, seen = [], {id(group[GRIPPER])}
    for n in names:
        if id(group[n]) not in seen:
            seen.add(id(group[n]))
            out.append([m for m in names if m in group[n]])
    return out


class RandomCollector:
    """Random Self-Replay. Start poses are uniform around the bottleneck (see the config)."""

    def __init__(self, cfg: CollectorConfig, labels: LabelConfig, task, robot, demo: Demo,
                 store: TrajectoryStore, trajectories_per_stage: int, seed: int):
        self.cfg, self.labels = cfg, labels
        self.task, self.robot, self.demo, self.store = task, robot, demo, store
        self.per_stage = trajectories_per_stage
        self.seed = seed
        self.limits = velocity_limits(robot.cfg.max_linear_speed, robot.cfg.max_yaw_rate)
        self.progress_bar = None  # a tqdm bar counting trajectory files, while run() runs
        # Per stage >= 1: where the previous stage's replayed interaction (or the last
        # re-grasp) left the gripper, and how many re-grasps the stage has had.
        self.interaction_ends: dict[int, np.ndarray] = {}
        self.regrasped: dict[int, int] = {}

    # -- start poses ---------------------------------------------------------------------------
    def own_or_task(self, key: str) -> float:
        """``collector.<key>`` where it is set, else the task's ``task.<key>``
        (:data:`srlab.config.test_time.NULL_MEANS`)."""
        own = getattr(self.cfg, key)
        return getattr(self.task.cfg, key) if own is None else own

    @property
    def near_yaw_deg(self) -> float:
        """Full yaw range of near starts."""
        return self.own_or_task("near_yaw_deg")

    def sample_start(self, stage: int, index: int,
                     rng: np.random.Generator | None = None) -> np.ndarray:
        """A start pose (4,) for trajectory ``index`` of ``stage``, from its own stream
        (or from ``rng`` if given)."""
        cfg = self.cfg
        rng = generator(self.seed, COLLECT, stage, index) if rng is None else rng
        low, high = np.asarray(self.robot.cfg.workspace_low), np.asarray(self.robot.cfg.workspace_high)
        end = self.interaction_ends.get(stage)
        if end is not None and index < cfg.interaction_end_starts:
            # Where a test episode begins this stage: the previous interaction's end (the
            # first exactly there, the others close by), which random starts around this
            # stage's bottleneck seldom show.
            jitter = np.zeros(4) if index == 0 else np.array([
                *rng.uniform(-0.5, 0.5, 2) * cfg.near_xy, rng.uniform(0, 0.5) * cfg.near_z,
                rng.uniform(-0.25, 0.25) * math.radians(self.near_yaw_deg)])
            pose = end + jitter
            pose[3] = wrap_angle(pose[3])
            pose[:3] = np.clip(pose[:3], low, high)
            return pose
        return self.start_around_bottleneck(stage, rng)

    def start_around_bottleneck(self, stage: int, rng: np.random.Generator) -> np.ndarray:
        """A start pose (4,) around ``stage``'s bottleneck: in the near box or the far one."""
        cfg = self.cfg
        bottleneck = self.bottleneck(stage)
        low, high = np.asarray(self.robot.cfg.workspace_low), np.asarray(self.robot.cfg.workspace_high)
        far = rng.random() >= cfg.near_fraction
        if not far:
            xy_range, z_top, yaw_range = np.full(2, cfg.near_xy), bottleneck[2] + cfg.near_z, self.near_yaw_deg
            z_bottom = bottleneck[2] - cfg.near_z_below
        else:
            xy_range, z_top, yaw_range = np.asarray(cfg.xy_range), cfg.z_max, cfg.yaw_range_deg
            z_bottom = bottleneck[2]
        xy = bottleneck[:2] + rng.uniform(-1, 1, 2) * xy_range
        z = rng.uniform(z_bottom, max(bottleneck[2], z_top))
        if far and cfg.yaw_distribution == "triangular":
            spread = rng.uniform(-0.25, 0.25) + rng.uniform(-0.25, 0.25)
        else:
            spread = rng.uniform(-0.5, 0.5)
        yaw = bottleneck[3] + spread * math.radians(yaw_range)
        if not far and cfg.near_turn_share and rng.random() < cfg.near_turn_share:
            # At the bottleneck's place, turned: the return turns in place (see the config).
            xy = bottleneck[:2] + rng.uniform(-1, 1, 2) * cfg.near_turn_xy
            z = bottleneck[2] + rng.uniform(0, 0.01)
        if not far and cfg.near_flip_share and rng.random() < cfg.near_flip_share:
            # Beside the bottleneck turned by a half turn: what a reach that would arrive
            # flipped sees, labelled with its true yaw (references that look alike turned round).
            yaw += math.pi
        pose = np.array([*xy, z, wrap_angle(yaw)])
        pose[:3] = np.clip(pose[:3], low, high)
        return pose

    # -- one return trajectory -----------------------------------------------------------------
    def other_objects(self, stage: int) -> list[str]:
        """Placed objects this stage is not about: not its reference, not held, not touching.

        Their pixels are recorded (from the simulator's segmentation) so training can decouple
        them from the labels: in the one scene Self-Replay sees they never move relative to the
        reference object, which would otherwise teach the networks to reach relative to them.
        """
        robot, reference = self.robot, self.demo.references[stage]
        keep = set()
        for body in {reference} | {o.body for o in self.task.objects if robot.touching_gripper(o.body)}:
            keep |= {body} | {robot.model.body(int(b)).name for b in robot.contacts(body)}
        return [o.body for o in self.task.objects if o.body not in keep]

    def segments(self, others: list[str] | None) -> np.ndarray:
        """(H, W) uint8 segmentation of the wrist image now: classes 0 table, 1 ``others``,
        2 the rest, and the object groups (:func:`srlab.data.dataset.pack_segments`)."""
        bodies = self.robot.pixel_bodies()
        groups = object_groups(self.task, self.robot)
        return pack_segments(self.robot.body_classes([others or []], bodies),
                             self.robot.body_classes(groups, bodies), len(groups))

    def return_to_bottleneck(self, bottleneck: np.ndarray, grip: float,
                             others: list[str] | None = None,
                             rng: np.random.Generator | None = None):
        """Drive back under the reaching controller; returns images, poses and segmentations
        (0 table, 1 ``others``, 2 anything else: the reference, a held object, the gripper).

        With ``collector.return_noise`` and an ``rng``, the executed command is the
        controller's plus a slowly varying disturbance of that fraction of its size (so it
        fades as the bottleneck nears): the returns wander instead of running straight, and
        the frames near the bottleneck are reached from every side. Labels come from the
        poses, so they stay exact (DART, Laskey et al. 2017)."""
        robot = self.robot
        images, poses, masks = [], [], []
        stop_yaw = math.radians(self.cfg.stop_yaw_deg)
        noise = np.zeros(4)
        for _ in range(self.cfg.max_steps_per_trajectory):
            pose = robot.pose()
            images.append(robot.observe())
            poses.append(pose)
            masks.append(self.segments(others))
            rel = relative_bottleneck(pose, bottleneck)
            if np.linalg.norm(rel[:3]) < self.cfg.stop_position and abs(rel[3]) < stop_yaw:
                break
            velocity = reach_velocity(rel, self.labels, self.limits)[0]
            if self.cfg.return_noise and rng is not None:
                # An Ornstein-Uhlenbeck disturbance (correlation time about 0.25 s).
                noise = 0.8 * noise + 0.6 * rng.standard_normal(4)
                size = np.array([np.linalg.norm(velocity[:3])] * 3 + [abs(velocity[3])])
                velocity = velocity + self.cfg.return_noise * size * noise
            robot.step(np.append(velocity, grip))
        return np.array(images, dtype=np.uint8), np.array(poses), np.array(masks, dtype=np.uint8)

    def record_return(self, stage: int, index: int, start: np.ndarray, others: list[str],
                      meta: dict | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Go to ``start`` (not recorded), return to the bottleneck recording, write the file;
        returns what was recorded (images, poses, segmentations)."""
        bottleneck = self.bottleneck(stage)
        self.robot.move_to(start)
        with self.light(stage, index):
            images, poses, masks = self.return_to_bottleneck(
                bottleneck, float(self.demo.interaction_actions[stage][0][4]), others,
                generator(self.seed, COLLECT, RETURN_NOISE, stage, index))
        self.store.write(stage, index, images, poses, bottleneck, masks, meta)
        self.advance(stage)
        return images, poses, masks

    @property
    def light_share(self) -> float:
        """Share of returns recorded under a light of their own."""
        return self.own_or_task("light_share")

    def light(self, stage: int, index: int):
        """The light trajectory ``index`` of ``stage`` is recorded under (a ``with`` context):
        for :attr:`light_share` of them a random key light (:func:`random_light`), from the
        trajectory's own stream; else the scene's."""
        cfg, share = self.cfg, self.light_share
        rng = generator(self.seed, COLLECT, LIGHTS, stage, index)
        if not share or rng.random() >= share:
            return nullcontext()
        return lighting(self.robot.model, **random_light(
            rng, cfg.light_elevation_deg, cfg.light_brightness, cfg.light_headlight))

    def advance(self, stage: int) -> None:
        """One more trajectory file of ``stage`` on the progress bar, if there is one."""
        if self.progress_bar is not None:
            self.progress_bar.set_postfix_str(
                f"stage {stage + 1}/{self.demo.num_stages}, {self.store.frames(stage)} frames",
                refresh=False)
            self.progress_bar.update(1)

    def replay_interaction(self, stage: int, state: dict) -> None:
        """From the bottleneck, replay the demo's interaction: the scene moves to the next stage."""
        robot = self.robot
        oracle_stage(robot, self.demo, stage, self.bottleneck(stage))
        state["replays"].append({"stage": stage, "progress_after": self.task.progress(robot),
                                 "end_pose": [float(v) for v in robot.pose()]})
        self.interaction_ends[stage + 1] = robot.pose()
        log.info("stage %d collected; after replaying its interaction the scene shows %d "
                 "stage(s) done", stage, state["replays"][-1]["progress_after"])

    def restore_interaction_ends(self, state: dict) -> None:
        """After a resume: where each replay (or the last re-grasp) left the gripper, and how
        many re-grasps each stage had (saved with the state)."""
        for replay in state["replays"]:
            if "end_pose" in replay:
                self.interaction_ends[replay["stage"] + 1] = np.asarray(replay["end_pose"])
        for stage, regrasp in state.get("regrasps", {}).items():
            self.regrasped[int(stage)] = regrasp["count"]
            self.interaction_ends[int(stage)] = np.asarray(regrasp["end_pose"])

    # -- grasps other than the demo's ------------------------------------------------------------
    def bottleneck(self, stage: int) -> np.ndarray:
        """(4,) the bottleneck the stage's returns go to: the demo's; after a re-grasp, where
        the gripper must be to hold the object where the demo had it (the true poses)."""
        if self.regrasped.get(stage):
            return self.demo.true_bottleneck(self.robot, stage)
        return self.demo.bottleneck_poses[stage]

    def regrasp_due(self, stage: int, index: int, span: int) -> bool:
        """Whether re-grasp number ``regrasped + 1`` comes before return ``index`` of the
        ``span`` returns the grasps share (evenly) in a stage entered holding an object."""
        held = self.demo.held
        if not self.cfg.regrasps or stage == 0 or not held or not held[stage] \
                or held[stage - 1] == held[stage]:
            return False
        n = self.regrasped.get(stage, 0) + 1
        return n <= self.cfg.regrasps and index == round(n * span / (self.cfg.regrasps + 1))

    def regrasp(self, stage: int, index: int, state: dict) -> None:
        """Put the held object back (the grasp's interaction run backwards, from where it
        ended), take it again from the grasp's bottleneck moved by a random offset, and go on
        collecting with the object held that way. Saved with the state."""
        robot, demo, cfg = self.robot, self.demo, self.cfg
        grasp = demo.interaction_actions[stage - 1]
        rng = generator(self.seed, COLLECT, REGRASP, stage, index)
        offset = np.array([*rng.uniform(-1, 1, 2) * cfg.regrasp_xy, 0.0,
                           rng.uniform(-0.5, 0.5) * math.radians(cfg.regrasp_yaw_deg)])
        for attempt in (offset, np.zeros(4)):
            robot.move_to(self.interaction_ends[stage])
            for action in reversed_actions(grasp):
                robot.step(action)
            robot.move_to(compose(demo.bottleneck_poses[stage - 1], attempt))
            for action in grasp:
                robot.step(action)
            if robot.touching_gripper(demo.held[stage]) and self.task.progress(robot) >= stage:
                break
            log.warning("stage %d: the re-grasp from offset %s failed; taking the demo's grasp",
                        stage, np.round(attempt, 4).tolist())
        else:
            raise CollectionError(f"stage {stage}: re-grasping {demo.held[stage]} failed twice "
                                  "(collector.regrasps=0 collects with the demo's grasp only)")
        n = self.regrasped.get(stage, 0) + 1
        self.regrasped[stage] = n
        self.interaction_ends[stage] = robot.pose()
        state.setdefault("regrasps", {})[str(stage)] = {
            "count": n, "end_pose": [float(v) for v in robot.pose()],
            "offset": [float(v) for v in offset]}
        self.store.save_state(state, robot.get_state())

    @classmethod
    def from_config(cls, cfg, task, robot, demo, store):
        """The collector of a run's validated :class:`srlab.config.Config`."""
        return cls(cfg.collector, cfg.labels, task, robot, demo, store,
                   cfg.budget.trajectories_per_stage, cfg.seed)

    # -- the whole collection ------------------------------------------------------------------
    def run(self, progress_bar=None) -> dict:
        """Collect every stage, resuming from the store's checkpoint. Returns a summary."""
        robot, demo = self.robot, self.demo
        if self.cfg.regrasps:
            reconstruct_held(demo, self.task, robot)  # (demo files from before it was kept)
        resumed = self.store.load_state()
        if resumed is None:
            # The operator's one reset of the scene to the demo configuration.
            robot.reset(demo.placement)
            state = {"stage": 0, "index": 0, "replays": []}
            self.store.save_state(state, robot.get_state())
        else:
            state, sim = resumed
            robot.set_state(sim)
        self.restore_interaction_ends(state)
        self.progress_bar = progress_bar
        if progress_bar is not None:
            progress_bar.unit = "traj"
            progress_bar.reset(total=self.per_stage * demo.num_stages)
            progress_bar.update(state["stage"] * self.per_stage + state["index"])
        frames_budget = self.cfg.frames_per_stage
        while state["stage"] < demo.num_stages:
            j = state["stage"]
            others = self.other_objects(j)
            while (state["index"] < self.per_stage if frames_budget is None
                   else self.store.frames(j) < frames_budget):
                k = state["index"]
                if self.regrasp_due(j, k, self.per_stage):
                    self.regrasp(j, k, state)
                self.record_return(j, k, self.sample_start(j, k), others,
                                   {"grasp": self.regrasped.get(j, 0)})
                state["index"] = k + 1
                self.store.save_state(state, robot.get_state())
            self.replay_interaction(j, state)
            state["stage"], state["index"] = j + 1, 0
            self.store.save_state(state, robot.get_state())
        return {"replays": state["replays"], "robot_time_s": robot.sim_time,
                "resets": 1, "sizes": self.store.sizes(),
                "fingerprint": self.store.fingerprint()}
