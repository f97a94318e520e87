"""The robot backend: a floating parallel-jaw gripper with a wrist camera, in MuJoCo.

The gripper body carries a free joint welded to a mocap target. Each control step the target
moves at the commanded velocity (clipped to the backend's limits) through the ``substeps``
physics steps, staying inside the workspace. Fingers are position servos; a grasp holds only by contact
and friction. The camera is rigidly mounted on the gripper, so it moves with it.

Frames and shapes:
    pose:     (4,) world frame, (x, y, z, yaw) of the tool centre point (TCP).
    action:   (5,) gripper frame, (v_x, v_y, v_z [m/s], v_yaw [rad/s], grip), grip > 0.5 closes.
    image:    (H, W, 3) uint8, the wrist camera; depth (H, W) float32, m along its axis.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable, Iterable, Mapping, Optional, Sequence

import mujoco
import numpy as np

from srlab.config import RobotConfig
from srlab.sim.geometry import (
    compose, gripper_to_world, quat_from_yaw, world_to_gripper, wrap_angle, yaw_from_quat,
)
from srlab.sim.scene import PREFIX, use_egl_if_headless, build_model

# What :meth:`MujocoGripper.touching_pairs` calls the gripper.
GRIPPER = "gripper"
# Warnings that mean the simulation state can no longer be trusted.
_FATAL_WARNINGS = ("mjWARN_BADQPOS", "mjWARN_BADQVEL", "mjWARN_BADQACC")
# Deeper than this (m) between two geoms is a blow-up, not a contact.
MAX_PENETRATION = 0.02


def block_mean(image: np.ndarray, factor: int) -> np.ndarray:
    """uint8 (factor H, factor W, C) -> (H, W, C): each pixel the rounded mean of its factor x
    factor samples (anti-aliasing: an edge that moves a fraction of a pixel changes its
    pixel's colour by that fraction). Sums of whole rows, then of whole columns: the same
    integers as numpy's reduction over the two block axes in about a tenth of its time."""
    h, w, c = image.shape[0] // factor, image.shape[1] // factor, image.shape[2]
    samples = image.reshape(h, factor, w * factor * c).astype(np.uint16)
    rows = sum(samples[:, i] for i in range(1, factor)) + samples[:, 0]
    cols = rows.reshape(h, w, factor, c)
    total = sum(cols[:, :, i] for i in range(1, factor)) + cols[:, :, 0]
    return ((total + factor * factor // 2) // (factor * factor)).astype(np.uint8)


class PhysicsError(RuntimeError):
    """The simulation diverged (NaN, bad accelerations, deep penetration)."""


class MujocoGripper:
    """The simulated robot and its scene. ``cfg`` is a :class:`srlab.config.RobotConfig`."""

    def __init__(self, cfg: RobotConfig, scene_xml: Path, distractors: Sequence = ()):
        self.cfg = cfg
        self.model = build_model(scene_xml, cfg.finger_friction, cfg.physics_timestep, distractors)
        self.data = mujoco.MjData(self.model)
        self.dt = cfg.control_dt
        self.substeps = cfg.substeps
        self._body = self.model.body(f"{PREFIX}gripper").id
        self._mocap = self.model.body(f"{PREFIX}gripper_target").mocapid[0]
        self._free_qadr = self.model.joint(f"{PREFIX}gripper_free").qposadr[0]
        self._finger_act = [self.model.actuator(f"{PREFIX}{s}_finger").id for s in ("left", "right")]
        self._finger_qadr = [self.model.joint(f"{PREFIX}{s}_finger").qposadr[0] for s in ("left", "right")]
        self._finger_bodies = {self.model.body(f"{PREFIX}{s}_finger").id for s in ("left", "right")}
        self._camera = self.model.camera(f"{PREFIX}wrist").id
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}
        # image_size renderers of one other kind each ("segmentation", "depth"), made when asked
        self._modal: dict[str, mujoco.Renderer] = {}
        self._low = np.asarray(cfg.workspace_low, float)
        self._high = np.asarray(cfg.workspace_high, float)
        self._fatal = [getattr(mujoco.mjtWarning, w) for w in _FATAL_WARNINGS]
        self.target = np.asarray(cfg.start_pose, float).copy()
        self.closed = False
        self.steps = 0  # control steps since reset

    # -- state -------------------------------------------------------------------------------
    def reset(self, placement: Optional[Mapping[str, np.ndarray]] = None,
              gripper_pose: Optional[np.ndarray] = None) -> None:
        """Home keyframe, objects at ``placement`` (name -> world pose), gripper open at start."""
        if self.model.nkey:
            mujoco.mj_resetDataKeyframe(self.model, self.data, 0)
        else:
            mujoco.mj_resetData(self.model, self.data)
        for name, pose in (placement or {}).items():
            self.set_body_pose(name, pose)
        pose = np.asarray(self.cfg.start_pose if gripper_pose is None else gripper_pose, float)
        self._place_gripper(pose)
        for adr in self._finger_qadr:
            self.data.qpos[adr] = self.cfg.finger_open
        self.data.ctrl[self._finger_act] = self.cfg.finger_open
        self.closed = False
        self.steps = 0
        mujoco.mj_forward(self.model, self.data)
        self._check_physics()

    def get_state(self) -> dict[str, np.ndarray]:
        """Everything needed to continue exactly from here (physics, target, grip, counters)."""
        sig = mujoco.mjtState.mjSTATE_INTEGRATION
        physics = np.empty(mujoco.mj_stateSize(self.model, sig))
        mujoco.mj_getState(self.model, self.data, physics, sig)
        return {"physics": physics, "target": self.target.copy(),
                "closed": np.array(self.closed), "steps": np.array(self.steps)}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """Restore a :meth:`get_state` snapshot (after a crash, the world is where it was)."""
        sig = mujoco.mjtState.mjSTATE_INTEGRATION
        if state["physics"].shape != (mujoco.mj_stateSize(self.model, sig),):
            raise ValueError("simulator state does not match this scene")
        mujoco.mj_setState(self.model, self.data, state["physics"], sig)
        self.target = np.asarray(state["target"], float).copy()
        self.closed = bool(state["closed"])
        self.steps = int(state["steps"])
        mujoco.mj_forward(self.model, self.data)

    def _place_gripper(self, pose: np.ndarray) -> None:
        adr = self._free_qadr
        self.data.qpos[adr:adr + 3] = pose[:3]
        self.data.qpos[adr + 3:adr + 7] = quat_from_yaw(pose[3])
        self.data.qvel[self.model.joint(f"{PREFIX}gripper_free").dofadr[0]:][:6] = 0
        self.target = pose.copy()
        self._write_target()

    def _write_target(self) -> None:
        self.data.mocap_pos[self._mocap] = self.target[:3]
        self.data.mocap_quat[self._mocap] = quat_from_yaw(self.target[3])

    def pose(self) -> np.ndarray:
        """(4,) world pose of the TCP, read from the simulator's kinematics."""
        return np.array([*self.data.xpos[self._body], yaw_from_quat(self.data.xquat[self._body])])

    def body_pose(self, name: str) -> np.ndarray:
        """(4,) world pose (x, y, z, yaw) of a body of the scene."""
        body = self.model.body(name).id
        return np.array([*self.data.xpos[body], yaw_from_quat(self.data.xquat[body])])

    def body_quat(self, name: str) -> np.ndarray:
        return self.data.xquat[self.model.body(name).id].copy()

    def set_body_pose(self, name: str, pose: np.ndarray) -> None:
        """Place a free body at rest at ``pose`` (upright, rotated by yaw)."""
        joint = self.model.body(name).jntadr[0]
        if joint < 0 or self.model.jnt_type[joint] != mujoco.mjtJoint.mjJNT_FREE:
            raise ValueError(f"body '{name}' has no free joint to place")
        adr, dof = self.model.jnt_qposadr[joint], self.model.jnt_dofadr[joint]
        self.data.qpos[adr:adr + 3] = pose[:3]
        self.data.qpos[adr + 3:adr + 7] = quat_from_yaw(pose[3])
        self.data.qvel[dof:dof + 6] = 0

    def contacts(self, body: str) -> set[int]:
        """Ids of the bodies touching ``body``."""
        bid = self.model.body(body).id
        touching = set()
        for c in self.data.contact[: self.data.ncon]:
            b1, b2 = self.model.geom_bodyid[c.geom1], self.model.geom_bodyid[c.geom2]
            if b1 == bid:
                touching.add(int(b2))
            elif b2 == bid:
                touching.add(int(b1))
        return touching

    def touching_pairs(self, bodies: Sequence[str]) -> set[tuple[str, str]]:
        """Pairs of ``bodies``, and of a body with :data:`GRIPPER` (the gripper and its
        fingers), in contact now; a part counts with the body it hangs from."""
        names = {self.model.body(b).id: b for b in bodies}
        names[self._body] = GRIPPER
        geoms = np.asarray(self.data.contact.geom)[: self.data.ncon]
        pairs = set()
        for a, b in self.model.body_rootid[self.model.geom_bodyid[geoms]].tolist():
            a, b = names.get(a), names.get(b)
            if a and b and a != b:
                pairs.add((min(a, b), max(a, b)))
        return pairs

    def holding(self, body: str) -> bool:
        """Both fingers touch ``body`` while the gripper is closed."""
        return self.closed and self._finger_bodies <= self.contacts(body)

    def fingers(self) -> float:
        """The fingers' mean opening (m per finger; 0 closed on nothing), as the gripper
        senses it."""
        return float(np.mean(self.data.qpos[self._finger_qadr]))

    def touching_gripper(self, body: str) -> bool:
        gripper = self._finger_bodies | {self._body}
        return bool(gripper & self.contacts(body))

    @property
    def sim_time(self) -> float:
        return float(self.data.time)

    # -- control -----------------------------------------------------------------------------
    def clip_velocity(self, velocity: np.ndarray) -> np.ndarray:
        """The backend's velocity limits: linear speed norm and yaw rate."""
        v = np.array(velocity[:4], dtype=float)
        speed = np.linalg.norm(v[:3])
        if speed > self.cfg.max_linear_speed:
            v[:3] *= self.cfg.max_linear_speed / speed
        v[3] = np.clip(v[3], -self.cfg.max_yaw_rate, self.cfg.max_yaw_rate)
        return v

    def step(self, action: np.ndarray) -> None:
        """Execute one control step of ``action`` (5,), gripper frame (see module doc)."""
        action = np.asarray(action, dtype=float)
        if action.shape != (5,) or not np.isfinite(action).all():
            raise ValueError(f"action must be 5 finite numbers, got {action!r}")
        actual = self.pose()
        velocity = gripper_to_world(self.clip_velocity(action[:4]), actual[3])
        target = self.target + velocity * self.dt
        target[:3] = np.clip(target[:3], self._low, self._high)
        # Anti wind-up: a blocked gripper must not pull its target away and then lunge. A
        # moving gripper trails its target by about a millimetre, so the bound is two steps.
        lag = target[:3] - actual[:3]
        max_lag = 2 * self.cfg.max_linear_speed * self.dt
        if np.linalg.norm(lag) > max_lag:
            target[:3] = actual[:3] + lag * max_lag / np.linalg.norm(lag)
        start, turn = self.target, wrap_angle(target[3] - self.target[3])
        target[3] = wrap_angle(target[3])
        self.target = target
        self.closed = bool(action[4] > 0.5)
        self.data.ctrl[self._finger_act] = 0.0 if self.closed else self.cfg.finger_open
        # The target moves at the commanded velocity through the control step, not in one
        # jump at its start: a jump is a jerk of several g that shakes a held object loose
        # (a fork fell out of the grasp within 20 returns); a velocity-controlled arm moves
        # smoothly.
        for i in range(1, self.substeps + 1):
            f = i / self.substeps
            self.data.mocap_pos[self._mocap] = start[:3] + f * (target[:3] - start[:3])
            self.data.mocap_quat[self._mocap] = quat_from_yaw(start[3] + f * turn)
            mujoco.mj_step(self.model, self.data)
        # mj_step leaves poses and contacts as they were before its last integration; bring
        # them up to date so what is read now (and after a restore) is the current state.
        mujoco.mj_forward(self.model, self.data)
        self.steps += 1
        self._check_physics()

    def open_gripper(self) -> None:
        """Command the fingers open (they open over the next steps)."""
        self.closed = False
        self.data.ctrl[self._finger_act] = self.cfg.finger_open

    def forward(self) -> None:
        """Recompute poses and contacts after the state was edited (objects moved by hand)."""
        mujoco.mj_forward(self.model, self.data)

    def grip_command(self) -> float:
        return 1.0 if self.closed else 0.0

    def steps_to(self, goal: np.ndarray) -> int:
        """Control steps for a straight line from the current target to ``goal`` at the limits."""
        delta = np.asarray(goal, float) - self.target
        lin = np.linalg.norm(delta[:3]) / self.cfg.max_linear_speed
        ang = abs(float(wrap_angle(delta[3]))) / self.cfg.max_yaw_rate
        return max(1, math.ceil(max(lin, ang) / self.dt - 1e-9))

    def move_to(self, goal: np.ndarray, on_step: Optional[Callable[[], None]] = None,
                settle: bool = True) -> int:
        """Straight line to ``goal`` (4,) at the velocity limits, keeping the grip.

        ``on_step`` is called before every control step (to observe and record). Returns the
        number of control steps taken.
        """
        goal = np.asarray(goal, float).copy()
        goal[:3] = np.clip(goal[:3], self._low, self._high)
        goal[3] = wrap_angle(goal[3])
        n = self.steps_to(goal)
        taken = 0
        # Re-planned every step: if contact or the lag limit held the target back, the
        # remaining steps make it up, so the target always ends exactly on the goal.
        while taken < 3 * n + 10:
            delta = goal - self.target
            delta[3] = wrap_angle(delta[3])
            if np.abs(delta).max() < 1e-9:
                break
            world_velocity = delta / (self.steps_to(goal) * self.dt)
            action = np.append(world_to_gripper(world_velocity, self.pose()[3]), self.grip_command())
            if on_step is not None:
                on_step()
            self.step(action)
            taken += 1
        if settle:
            taken += self.settle(on_step)
        return taken

    def settle(self, on_step: Optional[Callable[[], None]] = None) -> int:
        """Hold still until the TCP is within tolerance of its target (bounded)."""
        hold = np.array([0, 0, 0, 0, self.grip_command()])
        for k in range(self.cfg.max_settle_steps):
            err = self.pose() - self.target
            if np.linalg.norm(err[:3]) < self.cfg.settle_tolerance and abs(wrap_angle(err[3])) < 1e-3:
                return k
            if on_step is not None:
                on_step()
            self.step(hold)
        return self.cfg.max_settle_steps

    def _check_physics(self) -> None:
        if not (np.isfinite(self.data.qpos).all() and np.isfinite(self.data.qvel).all()):
            raise PhysicsError("simulation state is NaN or infinite")
        for w in self._fatal:
            if self.data.warning[w].number:
                raise PhysicsError(f"MuJoCo warning {mujoco.mjtWarning(w).name}")
        if self.data.ncon and self.data.contact.dist[: self.data.ncon].min() < -MAX_PENETRATION:
            raise PhysicsError("deep penetration between geoms")

    def warnings(self) -> dict[str, int]:
        """MuJoCo's warning counters since reset, by name, only those that fired."""
        return {mujoco.mjtWarning(i).name: int(self.data.warning[i].number)
                for i in range(int(mujoco.mjtWarning.mjNWARNING)) if self.data.warning[i].number}

    # -- rendering ---------------------------------------------------------------------------
    def _renderer(self, height: int, width: int) -> mujoco.Renderer:
        key = (height, width)
        if key not in self._renderers:
            use_egl_if_headless()
            self._renderers[key] = mujoco.Renderer(self.model, height, width)
        return self._renderers[key]

    def _render_modal(self, kind: str) -> np.ndarray:
        """The wrist camera's ``kind`` ("segmentation" or "depth") render at image_size, one
        sample per pixel."""
        if kind not in self._modal:
            use_egl_if_headless()
            size = self.cfg.image_size
            self._modal[kind] = mujoco.Renderer(self.model, size, size)
            getattr(self._modal[kind], f"enable_{kind}_rendering")()
        renderer = self._modal[kind]
        renderer.update_scene(self.data, camera=self._camera)
        return renderer.render()

    def observe(self) -> np.ndarray:
        """(H, W, 3) uint8 wrist-camera image."""
        size, factor = self.cfg.image_size, self.cfg.supersample
        renderer = self._renderer(size * factor, size * factor)
        renderer.update_scene(self.data, camera=self._camera)
        image = renderer.render()
        if factor == 1:
            return image
        return block_mean(image, factor)

    def observe_depth(self) -> np.ndarray:
        """(H, W) float32 wrist-camera depth (m along the optical axis), at image_size with one
        sample per pixel: an RGB-D wrist camera's depth, for methods that need it."""
        return self._render_modal("depth").astype(np.float32)

    def wrist_camera(self) -> tuple[float, np.ndarray]:
        """(fovy in degrees, (4, 4) the camera's pose in the gripper frame): camera axes as
        MuJoCo's (x right, y up, looking along -z), images' rows top first."""
        rotation, pose = np.zeros(9), np.eye(4)
        mujoco.mju_quat2Mat(rotation, self.model.cam_quat[self._camera])
        pose[:3, :3], pose[:3, 3] = rotation.reshape(3, 3), self.model.cam_pos[self._camera]
        return float(self.model.cam_fovy[self._camera]), pose

    def pixel_bodies(self) -> np.ndarray:
        """(H, W) int wrist-camera segmentation: each pixel's root body id (a part counts with
        the placed object it hangs from, as a button with its base; 0 the table, -1 none)."""
        seg = self._render_modal("segmentation")
        geom_body = np.append(self.model.geom_bodyid, -1)
        is_geom = seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM)
        body = np.where(is_geom, geom_body[np.where(is_geom, seg[..., 0], -1)], -1)
        return np.where(body >= 0, self.model.body_rootid[np.maximum(body, 0)], -1)

    def body_classes(self, groups: Sequence[Iterable[str]],
                     bodies: np.ndarray | None = None) -> np.ndarray:
        """(H, W) uint8 wrist-camera segmentation: pixel = 1 + index of the first group whose
        bodies it shows, 0 for the table and background, len(groups) + 1 for any other body.
        ``bodies``: :meth:`pixel_bodies` already rendered for this step."""
        root = self.pixel_bodies() if bodies is None else bodies
        # A class per body id (the first group a body is in), and 0 for -1 (no body) at the
        # end: one look-up per pixel.
        lookup = np.full(self.model.nbody + 1, len(groups) + 1, dtype=np.uint8)
        lookup[[0, -1]] = 0
        for g in reversed(range(len(groups))):
            lookup[[self.model.body(b).id for b in groups[g]]] = g + 1
        return lookup[root]

    def render(self, camera: str = "overview", height: int = 240, width: int = 320) -> np.ndarray:
        """(height, width, 3) uint8 image from a scene camera, for pictures and videos."""
        renderer = self._renderer(height, width)
        renderer.update_scene(self.data, camera=camera)
        return renderer.render()

    def close(self) -> None:
        for r in (*self._renderers.values(), *self._modal.values()):
            r.close()
        self._renderers.clear()
        self._modal.clear()

    def offset_pose(self, frame_body: str, offset: np.ndarray) -> np.ndarray:
        """World pose of ``offset`` given in the frame of ``frame_body``."""
        return compose(self.body_pose(frame_body), offset)
