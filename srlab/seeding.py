"""Every random draw of a run comes from a generator made here, never from global state.

Streams are keyed by purpose, so the demo configuration and the test configurations can never
coincide: the demo draws from ``(seed, DEMO)``, test episode ``i`` from ``(eval_seed, TEST, i)``.
"""

from __future__ import annotations

import random

import numpy as np

DEMO, TEST, COLLECT, TRAIN, ORACLE_ERROR, DISTRACTORS, DISTURBANCE = 0, 1, 2, 3, 7, 8, 9
REGRASP = 12  # sub-stream of COLLECT for the re-grasps' offsets (active.py's is 11)
RETURN_NOISE = 13  # sub-stream of COLLECT for the disturbances of collector.return_noise
# The behavioural-cloning baseline: its operator demonstrations (demo k's scene configuration
# from (seed, BC_DEMOS, 0, k, attempt), apart from the run's own demo and the test set) and
# the demos it holds out for validation (seed, BC_DEMOS, 1).
BC_DEMOS = 14
# The learned-interaction comparison's operator demos of each stage's interaction
# (srlab/methods/learned_interaction.py): demo k of stage j from (seed, INTERACTION_DEMOS, j, k,
# attempt).
INTERACTION_DEMOS = 15
# The DDPGfD baseline's exploration (srlab/methods/ddpgfd.py): exploration episode k's scene
# configuration from (seed, DDPGFD, 0, k), epoch e's minibatches from (seed, DDPGFD, 1, e) and
# its exploration noise from (seed, DDPGFD, 2, e).
DDPGFD = 16
LIGHTS = 17  # sub-stream of COLLECT for collector.light_share's lights (stage, trajectory index)


def generator(*key: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([int(k) for k in key]))


def demo_rng(seed: int) -> np.random.Generator:
    return generator(seed, DEMO)


def bc_demo_rng(seed: int, demo: int, attempt: int = 0) -> np.random.Generator:
    """The scene configuration of the BC baseline's ``demo``-th demonstration (``attempt``:
    the operator's retry after a failed one, a configuration of its own)."""
    return generator(seed, BC_DEMOS, 0, demo, attempt)


def bc_split_rng(seed: int) -> np.random.Generator:
    """Which of the BC baseline's demos are held out for validation."""
    return generator(seed, BC_DEMOS, 1)


def ddpgfd_rng(seed: int, draw: int, index: int) -> np.random.Generator:
    """DDPGfD's ``draw`` (0 an episode's scene, 1 an epoch's minibatches, 2 an epoch's
    exploration noise) for episode or epoch ``index``."""
    return generator(seed, DDPGFD, draw, index)


def eval_rng(eval_seed: int, episode: int) -> np.random.Generator:
    return generator(eval_seed, TEST, episode)


def seed_everything(seed: int) -> None:
    """Seed the global generators that third-party code (torch, Lightning) may touch."""
    random.seed(seed)
    np.random.seed(seed % 2**32)
    try:
        import torch
    except ImportError:
        return
    torch.manual_seed(seed)
