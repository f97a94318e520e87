"""Evaluation: test configurations the robot has never seen, judged by the task's predicate.

Returns numbers (per-episode records and their summary); the caller decides where they go.
"""

from __future__ import annotations

import math
from pathlib import Path

import imageio.v3 as iio
import numpy as np

from srlab.demonstration.demo import reconstruct_held
from srlab.evaluation.attribution import first_failure, true_stage
from srlab.evaluation.policy import Act, Observation, Policy
from srlab.evaluation.video import side_by_side, upscale
from srlab.learning.labels import velocity_limits
from srlab.seeding import eval_rng
from srlab.sim.geometry import compose, pose_error, wrap_angle
from srlab.sim.perturb import Disturbance, Perturbations
from srlab.sim.robot import PhysicsError

VIDEO_EVERY = 2  # keep every 2nd control step in the videos


def turn_deg(robot, demo, stage: int) -> float:
    """The yaw (deg, signed, in (-180, 180]) the gripper must turn to the stage's true
    bottleneck from where it is now."""
    return math.degrees(wrap_angle(demo.true_bottleneck(robot, stage)[3] - robot.pose()[3]))


def run_episode(task, robot, policy: Policy, demo, placement, max_steps: int,
                video: list | None = None, disturbance: Disturbance | None = None) -> dict:
    """One test episode of ``policy``; appends (overview | wrist) frames to ``video`` if given.
    ``demo``: the run's demonstration, for measuring against each stage's true bottleneck
    (whatever the method did with it). ``disturbance`` (if given) may undo one completed stage
    right after its replay."""
    limits = velocity_limits(robot.cfg.max_linear_speed, robot.cfg.max_yaw_rate)
    robot.reset(placement)
    policy.reset()
    alignments, end = [], "step_limit"

    def frame(wrist: np.ndarray | None = None) -> None:
        if video is not None and robot.steps % VIDEO_EVERY == 0:
            wrist = robot.observe() if wrist is None else wrist
            video.append(side_by_side(robot.render(height=128, width=170), upscale(wrist, 128)))

    def execute(actions: np.ndarray, framed: bool) -> None:
        for i, action in enumerate(actions):
            if i or not framed:
                frame()
            robot.step(action)

    def sensed(wrist: np.ndarray, pose: np.ndarray) -> Observation:
        """What the robot senses now: ``wrist``, ``pose`` and its gripper."""
        return Observation(wrist=wrist, pose=pose, step=robot.steps, fingers=robot.fingers(),
                           closed=robot.closed)

    def follow(act: Act) -> None:
        """The rest of an interaction acted closed-loop: ``act.follow`` of every step's
        observation, until it says the interaction is over (or the step limit)."""
        while robot.steps < max_steps:
            wrist = robot.observe()
            action = act.follow(sensed(wrist, robot.pose()))
            if action is None:
                return
            frame(wrist)
            robot.step(action)

    tolerance = (task.cfg.reached_position, math.radians(task.cfg.reached_yaw_deg))
    # Per stage, the yaw (deg, signed) from the gripper to the true bottleneck where the
    # stage's reach begins: at the start, then where each replayed interaction ends.
    turns = [turn_deg(robot, demo, 0)]
    trace = []  # what was decided against what was true, every step outside a replay
    try:
        while robot.steps < max_steps:
            wrist = robot.observe()  # one render serves the policy and the video
            frame(wrist)
            pose = robot.pose()  # the same until the robot steps
            act = policy.act(sensed(wrist, pose))
            scene_stage = true_stage(task, robot)
            j = scene_stage if act.stage is None else act.stage
            bottleneck = demo.true_bottleneck(robot, j)
            position, yaw = pose_error(pose, bottleneck)
            inside = position < tolerance[0] and yaw < tolerance[1]
            trace.append({**act.info, "step": robot.steps, "stage": j, "true_stage": scene_stage,
                          "position_mm": 1000 * position, "yaw_deg": math.degrees(yaw),
                          "below_mm": 1000 * (bottleneck[2] - pose[2]),
                          "inside": inside, "fired": act.replay,
                          "speed": float(np.max(np.abs(act.actions[0, :4]) / limits))})
            if not act.replay:
                execute(act.actions, framed=True)
                if act.done:
                    end = "done"
                    break
                continue
            alignment = {"stage": j, "step": robot.steps, "position_error_mm": 1000 * position,
                         "yaw_error_deg": math.degrees(yaw), "inside_tolerance": inside}
            if demo.held is not None and demo.held[j]:
                # ...and from the gripper to where the demo's gripper was (its offset from the
                # reference): which of the two the networks learnt to align, for diagnosis.
                offset = compose(robot.body_pose(demo.references[j]), demo.bottleneck_offsets[j])
                grip_position, grip_yaw = pose_error(pose, offset)
                alignment.update(gripper_position_error_mm=1000 * grip_position,
                                 gripper_yaw_error_deg=math.degrees(grip_yaw))
            alignments.append(alignment)
            if disturbance is not None:
                disturbance.stage_starts(j)
            execute(act.actions, framed=False)
            if act.follow is not None:
                follow(act)
            alignment["progress_after"] = task.progress(robot)
            if j + 1 < demo.num_stages and len(turns) == j + 1:
                turns.append(turn_deg(robot, demo, j + 1))
            if disturbance is not None:
                disturbance.stage_ended(j)
            if act.done:
                end = "done"
                break
    except PhysicsError as err:
        end = f"physics: {err}"
    progress = task.progress(robot) if not end.startswith("physics") else 0
    success = progress == task.num_stages
    record = {"success": success, "stages_completed": progress, "steps": robot.steps,
              "end": end, "alignments": alignments, "start_turn_deg": turns,
              "first_failure": first_failure(trace, alignments, end, success)}
    if disturbance is not None:
        record["disturbance"] = disturbance.applied
    return record


def evaluate(task, robot, policy: Policy, demo, episodes: int, eval_seed: int,
             max_steps: int, video_dir: Path | None = None, videos: int = 0,
             progress_bar=None, perturbations: Perturbations | None = None) -> list[dict]:
    """``policy`` on ``episodes`` test configurations (see :mod:`srlab.evaluation.policy`);
    ``demo``: the run's demonstration (see :func:`run_episode`). ``perturbations``: the eval
    config's distractors, lighting and disturbance, if any (their robot must be ``robot``);
    without them the test configurations are the same."""
    reconstruct_held(demo, task, robot)  # (demo files from before it was kept)
    records = []
    for i in range(episodes):
        if perturbations is None:
            placement, disturbance = task.sample_placement(eval_rng(eval_seed, i)), None
        else:
            placement = perturbations.placement(i)
            disturbance = perturbations.disturbance(i, placement)
        video = [] if video_dir is not None and i < videos else None
        record = run_episode(task, robot, policy, demo, placement, max_steps, video, disturbance)
        if video:
            video_dir.mkdir(parents=True, exist_ok=True)
            iio.imwrite(video_dir / f"episode_{i:03d}.gif", np.stack(video), duration=100, loop=0)
        records.append({"test_config": i, "eval_seed": eval_seed, **record})
        if progress_bar is not None:
            progress_bar.update(1)
    return records
