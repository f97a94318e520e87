"""srlab: Self-Replay (Di Palo & Johns, CoRL 2021) in MuJoCo, as a Hydra experiment framework.

``import srlab.envs`` registers every task as a Gymnasium env (``srlab/Cup-v0``, ...).
"""

import os
import warnings

# Offscreen rendering without a display; must be set before mujoco is imported.
os.environ.setdefault("MUJOCO_GL", "egl")
# Lightning 2.6 asks torch 2.13's pytree in a way torch now calls deprecated, on every fit; it
# is theirs to change and says nothing to a user of srlab.
warnings.filterwarnings("ignore", message=r".*isinstance\(treespec, LeafSpec\)` is deprecated")

# On several devices (trainer.devices) every process validates on all the validation frames
# (srlab/learning/datamodule.py), so Lightning's advice to average them over the processes is moot.
warnings.filterwarnings("ignore", message=r"It is recommended to use `self.log\('val/")

__version__ = "0.1.0"
