"""A task's MuJoCo model: its scene with the gripper attached (and any test-time
distractors), and the offscreen rendering backend it is drawn with."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Sequence

import mujoco

GRIPPER_XML = Path(__file__).resolve().parent / "robots" / "gripper.xml"
# The gripper's names in a compiled scene start with this.
PREFIX = "robot/"


def use_egl_if_headless() -> None:
    """Render with EGL when MuJoCo picked its OpenGL backend before srlab could ask for it.

    MuJoCo chooses the backend from MUJOCO_GL once, when ``mujoco`` is first imported; srlab
    sets MUJOCO_GL=egl only if unset and only on its own import, so after ``import mujoco;
    import srlab`` MuJoCo holds GLFW, which needs a display and fails headless. If MuJoCo saw
    MUJOCO_GL unset and the environment now asks for EGL (srlab set it) or Linux has no
    display, switch it to EGL; an explicit choice (MUJOCO_GL=glfw, osmesa, ...) is kept.
    """
    try:
        from mujoco.rendering.classic import gl_context
    except ImportError:  # another MuJoCo layout: leave it alone
        return
    if getattr(gl_context, "_MUJOCO_GL", None) != "":
        return
    wanted = os.environ.get("MUJOCO_GL", "").lower().strip()
    headless = sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if wanted == "egl" or (wanted == "" and headless):
        from mujoco.egl import GLContext

        gl_context.GLContext = GLContext
        gl_context._MUJOCO_GL = "egl"


def build_model(scene_xml: Path, finger_friction: float = 1.0, physics_timestep: float = 0.002,
                distractors: Sequence = ()) -> mujoco.MjModel:
    """Compile a task scene with the gripper attached at the world origin, plus the given
    :class:`srlab.sim.perturb.DistractorShape` bodies (test time only)."""
    spec = mujoco.MjSpec.from_file(str(scene_xml))
    if distractors:
        from srlab.sim.perturb import add_distractors

        add_distractors(spec, list(distractors))
    gripper = mujoco.MjSpec.from_file(str(GRIPPER_XML))
    spec.attach(gripper, prefix=PREFIX, frame=spec.worldbody.add_frame())
    model = spec.compile()
    model.opt.timestep = physics_timestep
    for side in ("left", "right"):
        model.geom(f"{PREFIX}{side}_pad").friction[0] = finger_friction
    return model
