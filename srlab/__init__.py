"""srlab: Self-Replay (Di Palo & Johns, CoRL 2021) in MuJoCo, as a Hydra experiment framework.

``import srlab.envs`` registers every task as a Gymnasium env (``srlab/Cup-v0``, ...).
"""

import os

# Offscreen rendering without a display; must be set before mujoco is imported.
os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
